#pragma once

#include <cstdint>
#include <optional>
#include <random>
#include <string>
#include <vector>

#include "sim/physics/driver.h"
#include "sim/physics/world.h"
#include "sim/tasks/task.h"

namespace tra::sim {

/// Scripted motion-primitive expert: runs a task's plan (pick and place, open or close a
/// drawer, sweep a cloth by pinching and dragging its leading edge, fold a cloth corner) as a
/// sequence of end-effector waypoints, each primitive planned from the world's state when it
/// starts. Produces only in-range actions.
class ScriptedExpert final : public Driver {
 public:
  /// With a placement seed, where a pick and place puts its object down (in a container, on a
  /// surface, in a table area) is drawn from a generator seeded with it, uniformly among the
  /// candidate spots that keep 1.5 cm clear of what is there already; without one it is the
  /// clearest spot, the middle unless another is clearly freer. The drawn spot makes the place a
  /// demonstration ends at a function of its goal alone, not of the order things were put there.
  explicit ScriptedExpert(std::vector<ExpertStep> plan,
                          std::optional<std::uint64_t> placement_seed = std::nullopt);
  Action act(const World& world) override;
  bool finished() const override { return finished_; }
  std::string name() const override { return "expert"; }
  /// The primitive and waypoint being executed, e.g. "pick_place mushroom: descend".
  std::string phase() const;

 private:
  struct Waypoint {
    Eigen::Vector3d position;
    double yaw = 0.0;
    double gripper = 1.0;
    double tolerance_m = 0.01;
    int hold_steps = 0;  ///< steps to stay once reached (grasps, releases)
    int max_steps = 15;
    std::string label;
    double max_move_m = 1.0;  ///< per step, below the action limit
    bool stay = false;        ///< hold still wherever the arm is, for hold_steps
  };
  // planned when the primitive starts; drawing a placement advances placement_rng_
  std::vector<Waypoint> plan_primitive(const ExpertStep& step, const World& world);
  // the current primitive's waypoints; after the last one, a wait for the scene to settle
  std::vector<Waypoint> plan_next(const World& world);

  std::vector<ExpertStep> plan_;
  std::optional<std::mt19937_64> placement_rng_;
  std::size_t primitive_ = 0;
  std::vector<Waypoint> waypoints_;
  std::size_t waypoint_ = 0;
  int steps_on_waypoint_ = 0;
  int held_ = 0;
  bool planned_ = false;
  bool finished_ = false;
};

/// Drives the first `expert_stages` stages of `task`'s plan with the scripted expert, then hands
/// the arm to `driver` for the rest: to tell a policy that cannot start a later stage from one
/// that never reaches the states where it starts. The expert's part ends when its plan does,
/// once the scene has settled. Records and logs under `driver`'s name. Throws InputError unless
/// the plan has more than `expert_stages` stages (none are left to the driver otherwise).
class HandoverDriver final : public Driver {
 public:
  HandoverDriver(const Task& task, std::size_t expert_stages, Driver& driver);
  Action act(const World& world) override;
  bool finished() const override { return driver_.finished(); }
  std::string name() const override { return driver_.name(); }
  /// Whether the expert has handed over.
  bool handed_over() const { return !expert_ || expert_->finished(); }

 private:
  std::optional<ScriptedExpert> expert_;  // none with no stages to drive
  Driver& driver_;
};

}  // namespace tra::sim
