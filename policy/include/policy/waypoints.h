#pragma once

#include <functional>
#include <string>
#include <vector>

#include "policy/chainer.h"

namespace tra::policy {

/// How a goal is reached by way of in-between states (Search on the Replay Buffer, contrastive
/// planning): the candidates are states the policy has seen tasks end in, the costs come from
/// its own temporal critic.
struct WaypointOptions {
  /// Go straight to the goal unless a path through waypoints is cheaper by more than this
  /// (nats of the row-normalised critic).
  double direct_margin = 0.5;
  /// Plan again every this many control steps.
  int replan_every = 5;
  /// At most this many waypoints on a path (stages before the goal's own).
  int max_waypoints = 3;
};

/// A path from the state now to the goal.
struct WaypointPath {
  std::vector<int> waypoints;  ///< candidates in order; empty: straight to the goal
  double cost = 0.0;           ///< of the path chosen, nats
  double direct_cost = 0.0;    ///< of going straight to the goal, nats
};

/// The cheapest path to the goal of at most `options.max_waypoints` candidates. `from_now`
/// holds K + 1 logits of the temporal critic, phi(s) . psi(target) scaled as trained, from the
/// state now to each of K candidates and then to the goal; `between` holds K rows of K + 1,
/// candidate i to each candidate and then to the goal (its own entry is ignored). Candidates
/// in `skip` are left out. Each row is normalised by a log-softmax over its targets and an
/// edge costs the negative log-probability; the path is taken only when it beats going
/// straight by more than `options.direct_margin`. Throws std::invalid_argument when the sizes
/// disagree.
WaypointPath plan_waypoints(const std::vector<double>& from_now,
                            const std::vector<std::vector<double>>& between,
                            const WaypointOptions& options, const std::vector<bool>& skip = {});

/// The candidates as they stand at one replanning: their labels, the critic's logits (as
/// plan_waypoints takes them) and which of them the state now already is.
struct WaypointGraph {
  std::vector<std::string> labels;  ///< for people, e.g. "the end of: put the corn on the plate"
  std::vector<double> from_now;
  std::vector<std::vector<double>> between;
  /// Candidates the state now looks like (reached); empty for none.
  std::vector<bool> here;
};

/// Heads for a goal through waypoints, planning again every few steps: the target to act on is
/// the first waypoint of the latest path, or the goal itself. The candidates may change from
/// one plan to the next (one made from the state now changes with it); a waypoint is reached
/// when the graph says the state is there, or when it is no longer among the candidates, and
/// is left out of every later plan. Its switches are PlanEvents (reason "start", "replanned",
/// "reached", "straight"), shown and recorded like a chained plan's.
class WaypointPlanner final {
 public:
  /// Throws std::invalid_argument when an option is out of range.
  explicit WaypointPlanner(WaypointOptions options = {});

  /// Call before acting at each control step (`step` counts from 0); `graph` is only called
  /// on the steps it plans. Returns the candidate of the latest graph to act on, -1 for the
  /// goal. Throws std::invalid_argument when the graph's sizes disagree.
  int step(int step, const std::function<WaypointGraph()>& graph);
  /// Whether the last step() changed the target (or set the first).
  bool switched() const { return switched_; }
  /// What the last step() heads for: a candidate's label, or kGoalLabel.
  const std::string& target() const { return target_; }
  const WaypointPath& path() const { return path_; }
  const std::vector<PlanEvent>& events() const { return events_; }
  /// The latest path as stages: each waypoint's label, then "the goal".
  std::vector<std::vector<std::string>> stages() const;

  static constexpr const char* kGoalLabel = "the goal";

 private:
  WaypointOptions options_;
  std::vector<std::string> reached_;
  std::vector<std::string> path_labels_;
  WaypointPath path_;
  std::string target_ = kGoalLabel;
  bool started_ = false;
  bool switched_ = false;
  std::vector<PlanEvent> events_;
};

}  // namespace tra::policy
