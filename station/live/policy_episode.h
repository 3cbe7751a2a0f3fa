#pragma once

// Private to station/live: a loaded policy driving one episode of the session (PolicyDriver), and
// what each of its control steps computes on the policy thread (PolicyStep).

#include <algorithm>
#include <functional>
#include <future>
#include <limits>
#include <memory>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include <nlohmann/json.hpp>

#include "policies/driving_policy.h"
#include "sim/physics/world.h"

namespace tra::station {

// A gallery goal as a policy sees it: psi of the task's goal state.
struct GoalRepresentation {
  std::string task;
  std::vector<float> psi;
};

// One control step of a policy episode, computed on the policy thread: the action, and beside it
// TRA's alignment phi(s).z and the gallery goal whose psi is nearest phi(s), for the live page.
struct PolicyStep {
  sim::Action action{};
  double inference_ms = 0, telemetry_ms = 0;
  double alignment = std::numeric_limits<double>::quiet_NaN();
  std::string nearest_goal;
  double nearest_similarity = std::numeric_limits<double>::quiet_NaN();
  nlohmann::json plan;  // a chained plan as it stands after this step; null when none
};

// A loaded policy driving one episode, as the simulation thread sees it: what it was conditioned
// on, the step being inferred on the policy thread, and the telemetry of the steps so far.
class PolicyDriver final {
 public:
  PolicyDriver(DrivingPolicy& policy, std::string conditioning, std::string goal_task,
               std::vector<GoalRepresentation> gallery)
      : policy_(policy),
        conditioning_(std::move(conditioning)),
        goal_task_(std::move(goal_task)),
        gallery_(std::make_shared<const std::vector<GoalRepresentation>>(std::move(gallery))) {}

  DrivingPolicy& policy() const { return policy_; }
  std::shared_ptr<const std::vector<GoalRepresentation>> gallery() const { return gallery_; }
  std::string name() const { return policy_.name(); }
  const std::string& checkpoint() const { return policy_.description().id; }
  const std::string& conditioning() const { return conditioning_; }
  const std::string& goal_task() const { return goal_task_; }

  // the step the policy thread is inferring, if any
  std::optional<std::future<PolicyStep>> pending;
  // what conditions the policy for this episode; it runs on the policy thread just before the
  // first step, so that a remote server's /reset never holds the simulation thread
  std::function<void(DrivingPolicy&, std::optional<sim::World>& policy_world)> prepare;

  void record(const PolicyStep& step);

  // what status.episode.policy says (docs/api.md)
  nlohmann::json telemetry() const;
  // what episode_ended says of the policy
  nlohmann::json summary() const;
  // the chained plan as of the last step (null when the instruction is carried out whole)
  const nlohmann::json& plan() const { return plan_; }

 private:
  double mean_inference_ms() const { return total_inference_ms_ / std::max(1, inferences_); }

  DrivingPolicy& policy_;
  std::string conditioning_, goal_task_;
  std::shared_ptr<const std::vector<GoalRepresentation>> gallery_;
  std::vector<double> alignment_;
  std::string nearest_goal_;
  nlohmann::json plan_;
  double nearest_similarity_ = std::numeric_limits<double>::quiet_NaN();
  double last_inference_ms_ = 0, total_inference_ms_ = 0, max_inference_ms_ = 0;
  double last_telemetry_ms_ = 0;
  int inferences_ = 0;
};

}  // namespace tra::station
