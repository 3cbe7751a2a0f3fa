#pragma once

#include <functional>
#include <optional>
#include <string>
#include <vector>

#include "sim/physics/driver.h"
#include "sim/physics/world.h"
#include "sim/tasks/staged_start.h"
#include "sim/tasks/task.h"

namespace tra::sim {

struct EpisodeOptions {
  using StepCallback = std::function<void(const World&, const Action&, const TaskProgress&)>;
  using SubstepCallback = std::function<void(const World&, int substep)>;

  /// Control steps at most; 0 takes the task's own limit.
  int step_limit = 0;
  /// End as soon as the task succeeds (policies); otherwise run until the driver finishes.
  bool stop_on_success = true;
  /// Keep every state, action and proprio reading in the result.
  bool record = true;
  /// Start from a staged start (sim/staged_start.h: episode_start with the scene's task file)
  /// where the scene's staged_starts draw comes up for the seed; otherwise, and by default, from
  /// the task's own start.
  bool staged_start = false;
  /// A staged start (as staged_start, which it implies) whose drawn goals are set up by the
  /// scripted expert doing their tasks, in the drawn order, from the task's own start (unrecorded, steps counted from 0 again after),
  /// rather than by placing their objects. The episode then starts where demonstrations of those
  /// tasks end: objects where the expert puts them, the arm where it retreats to (so
  /// arm_start_probability does not apply). A staged task whose goal the expert does not reach
  /// is left out of EpisodeResult::staged_tasks.
  bool staged_by_expert = false;
  /// Whether the expert that sets staged goals up puts things down at spots drawn from the seed
  /// (ScriptedExpert's placement seed) rather than at the clearest spot.
  bool random_placement = false;
  /// How often the arm starts away from home, over the table (draw_arm_start), as the end of
  /// another task's demonstration leaves it; 0 (the default) always starts it at home.
  double arm_start_probability = 0.0;
  /// Called once the world is reset, before the first step, with the start's progress, e.g. to
  /// render the first frame.
  std::function<void(const World&, const TaskProgress&)> on_start;
  /// Called after every step, e.g. to render frames.
  StepCallback on_step;
  /// Called after every physics substep of every step (World::step's after_substep), e.g. to
  /// render a video at more frames per second than the control rate.
  SubstepCallback on_substep;
};

/// What an episode did: its length, automatic score and, when recorded, its trajectory.
/// `states` holds the state before each action and the final one (steps + 1 entries).
struct EpisodeResult {
  std::string scene, task, instruction, driver;
  std::uint64_t seed = 0;
  /// The tasks whose goals the start set up (EpisodeStart::staged_tasks); empty if none.
  std::vector<std::string> staged_tasks;
  /// Whether the expert set the staged goals up (EpisodeOptions::staged_by_expert).
  bool staged_by_expert = false;
  /// Whether the arm started away from home (EpisodeOptions::arm_start_probability).
  bool arm_started_away = false;
  int steps = 0;
  TaskProgress progress;  ///< at the end of the episode
  std::optional<std::string> error;  ///< a SimulationError that ended the episode
  double wall_s = 0.0;
  std::vector<Action> actions;
  std::vector<Proprio> proprio;
  std::vector<WorldState> states;
};

/// The start run_episode resets to for `task` and `seed` under `options`: the task's own, or a
/// staged one (staged_start), with the arm drawn away from home (arm_start_probability).
/// Throws InputError as episode_start and draw_arm_start do.
EpisodeStart start_of_episode(const Scene& scene, const Task& task, std::uint64_t seed,
                              const EpisodeOptions& options);

/// Resets `world` with `seed` and the task's start (or a staged start, see EpisodeOptions), then
/// lets `driver` act until the task succeeds (if stop_on_success), the driver finishes, or the
/// step limit. A simulation error ends the episode and is reported in the result; the caller's
/// process keeps running.
EpisodeResult run_episode(World& world, const Task& task, Driver& driver, std::uint64_t seed,
                          const EpisodeOptions& options = {});

/// Runs `task`'s scripted expert from `seed` over its whole plan (not stopping at the first
/// success: the plan ends once the scene has settled), keeping the trajectory when `record`.
/// Leaves `world` in the episode's final state, e.g. a task's goal state. The episode starts as
/// `start` says (its staged_start, staged_by_expert, random_placement and arm_start_probability;
/// nothing else of it is used), so that the goal of a staged start comes from that same start.
/// The expert of `task` itself puts things at the clearest spot.
EpisodeResult run_expert_episode(World& world, const Task& task, std::uint64_t seed,
                                 bool record = true, const EpisodeOptions& start = {});

}  // namespace tra::sim
