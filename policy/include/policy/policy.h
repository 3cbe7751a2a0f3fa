#pragma once

#include <filesystem>
#include <memory>
#include <string>
#include <vector>

#include "policy/chainer.h"
#include "policy/checkpoint.h"
#include "policy/waypoints.h"
#include "sim/episodes/episode.h"
#include "sim/physics/world.h"

namespace tra::policy {

struct Observations;  // the model's input (policy/src/models/model.h)

/// Sets how many threads torch uses in this process (inference of one small network is fastest
/// on one; training sets its own).
void set_torch_threads(int threads);

/// How a policy reads what it is told. The defaults are what a shipped checkpoint runs with;
/// both off is the method as trained (plain TRA).
struct InferenceOptions {
  /// An instruction word it never trained on reads as the nearest trained one through WordNet
  /// (Vocabulary::encode with a Lexicon); off, such a word is the unknown token.
  bool wordnet = true;
  /// A composite instruction ("X and then Y", "the food items") is split into the scene's
  /// clauses (InstructionPlanner) and carried out one clause at a time (ClauseChainer), moving
  /// on by the policy's own representations. Needs phi and psi (tra, grif, awr); gcbc and lcbc
  /// take the instruction whole.
  bool chain = true;
  ChainOptions chain_options;
  /// A goal is reached by way of in-between states when the policy's temporal critic rates a
  /// path through them well above going straight (WaypointPlanner): the states its training
  /// demonstrations ended in (kept in the checkpoint) and, in state mode, the state at the
  /// start with one object moved to where the goal has it. Needs phi and psi and state mode.
  /// Off by default: on set C with tra-semantic it lowered the share of sub-goals met
  /// (policy/RESULTS.md), so a shipped checkpoint's best reading goes straight.
  bool waypoints = false;
  WaypointOptions waypoint_options;
};

/// A trained policy driving the arm: loaded from a checkpoint, conditioned on an instruction
/// (xi) or a goal (psi), it chooses each control step's action. Not thread-safe; one per
/// thread. Movable, not copyable.
class Policy final : public sim::Driver {
 public:
  /// Loads a checkpoint. With `scene`, it must have been trained on that scene. A pixels policy
  /// renders each observation itself (over_shoulder, at the size it learnt from) with a
  /// renderer of its own. Throws std::invalid_argument naming the file and what does not fit,
  /// or why a pixels policy cannot render.
  static std::unique_ptr<Policy> load(const std::filesystem::path& checkpoint,
                                      const std::string& scene = "",
                                      const InferenceOptions& options = {});
  ~Policy() override;
  Policy(const Policy&) = delete;
  Policy& operator=(const Policy&) = delete;

  const CheckpointInfo& info() const;
  const InferenceOptions& options() const;

  /// Conditions on an instruction: words unseen in training read as InferenceOptions::wordnet
  /// says, and a composite one is chained (chain() then says how far it has got). Throws
  /// std::invalid_argument for a method without language (gcbc).
  void condition_on_instruction(const std::string& instruction);
  /// The chained plan of the instruction conditioned on, as act() has carried it out so far;
  /// nullptr for a goal, a single clause, or chaining off.
  const ClauseChainer* chain() const;
  /// The waypoint plan of the goal conditioned on, as act() has carried it out so far; nullptr
  /// for an instruction, or where waypoints are off or cannot be planned (a pixels policy,
  /// gcbc, lcbc). Its first plan is made at the first act() after the conditioning.
  const WaypointPlanner* waypoints() const;
  /// What the head is conditioned on now: the clause being carried out when chained, else the
  /// instruction itself; for a goal planned through waypoints, the label of the one headed for
  /// ("the goal" at the end), else "".
  const std::string& acting_on() const;
  /// Conditions on a goal state (state mode): the proprio and object state of the goal.
  /// Throws std::invalid_argument for a method without goals (lcbc), a pixels policy (which
  /// needs the goal's image: the overload of a World) or an object state not of the
  /// checkpoint's scene.
  void condition_on_goal(const sim::Proprio& proprio, const std::vector<double>& object_state);
  /// Conditions on the world's current state as the goal: its state, or for a pixels policy its
  /// over_shoulder image and proprio.
  void condition_on_goal(const sim::World& goal);
  /// Conditions a pixels policy on a goal image of its camera (over_shoulder) at the frame size
  /// it was trained with (CheckpointInfo::frame_size, square), beside the arm's proprio in that
  /// goal: e.g. a researcher's own goal picture. Throws std::invalid_argument for a method
  /// without goals, a state policy, or an image of another size (naming both sizes).
  void condition_on_goal_image(const sim::Image& image, const sim::Proprio& proprio);
  /// "language", "goal", or "" before any conditioning.
  const std::string& conditioning() const;

  /// The action for the world now: motion clipped into the world's action limits, gripper 0 or
  /// 1. Throws std::runtime_error when not conditioned, or when the network's output is not
  /// finite (naming the component).
  sim::Action act(const sim::World& world) override;
  /// The action for an observation as the station records it, without a world: in state mode
  /// the proprio and the object state (sim::object_state's layout of the checkpoint's scene), in
  /// pixels mode the policy camera's frame at CheckpointInfo::frame_size and the proprio; the
  /// motion clipped into `limits` as act(world) clips it. Throws std::invalid_argument naming
  /// what does not fit (an object state of another size, a frame of another size or none), and
  /// what act(world) throws.
  sim::Action act(const sim::Proprio& proprio, const std::vector<double>& object_state,
                  const sim::Image* frame, const sim::ActionLimits& limits);
  std::string name() const override { return "policy:" + info().id; }

  /// phi(s) . z for the world now, cosine in [-1, 1]: TRA's learned progress towards the
  /// conditioning (NaN for gcbc and lcbc, which have no phi).
  double alignment(const sim::World& world);

  /// psi of a goal state, unit length (empty for lcbc, which has no psi): compare with
  /// state_representation() by a dot product, e.g. to name the gallery goal nearest to phi(s).
  std::vector<float> goal_representation(const sim::World& goal);
  /// phi of the world now, unit length (empty for gcbc and lcbc).
  std::vector<float> state_representation(const sim::World& world);
  /// xi of an instruction, unit length: the z the head reads when conditioned on it (aligned
  /// with psi for tra and grif). Throws std::invalid_argument for gcbc, as
  /// condition_on_instruction does.
  std::vector<float> instruction_representation(const std::string& instruction);

 private:
  struct Impl;
  explicit Policy(std::unique_ptr<Impl> impl);
  /// Throws std::invalid_argument unless the method takes goals (lcbc takes instructions only).
  void require_goals() const;
  sim::Action act_on(const Observations& observation, const sim::ActionLimits& limits);
  std::unique_ptr<Impl> impl_;
};

}  // namespace tra::policy
