#include "policies/driving_policy.h"

#include <stdexcept>

#include "base/inference_flags.h"
#include "policy/config.h"

namespace tra::station {
namespace {

class LocalPolicy final : public DrivingPolicy {
 public:
  explicit LocalPolicy(std::unique_ptr<policy::Policy> loaded) : policy_(std::move(loaded)) {
    const policy::CheckpointInfo& info = policy_->info();
    const policy::Method method = info.config.method;
    description_ = {info.id, policy::to_string(method), info.scene, policy::takes_language(method),
                    policy::takes_goals(method),
                    method != policy::Method::kGcbc && method != policy::Method::kLcbc};
  }

  const Description& description() const override { return description_; }

  nlohmann::json listing() const override {
    const policy::CheckpointInfo& info = policy_->info();
    nlohmann::json conditionings = nlohmann::json::array();
    if (description_.language) conditionings.push_back("language");
    if (description_.goals) conditionings.push_back("goal");
    return {{"id", info.id},
            {"driver", name()},
            {"path", info.path.string()},
            {"method", description_.method},
            {"mode", policy::to_string(info.config.mode)},
            {"scene", info.scene},
            {"conditionings", conditionings},
            {"alignment", description_.alignment},
            {"step", info.step},
            {"steps", info.config.steps},
            {"tasks", info.tasks},
            {"episodes", info.episodes},
            {"created_at", info.created_at},
            {"checkpoint", info}};
  }

  void condition_on_instruction(const std::string& instruction) override {
    policy_->condition_on_instruction(instruction);
  }
  void condition_on_goal(const sim::World& goal) override { policy_->condition_on_goal(goal); }
  void condition_on_goal_image(const sim::Image& image, const sim::Proprio& proprio) override {
    policy_->condition_on_goal_image(image, proprio);
  }
  sim::Action act(const sim::World& world) override { return policy_->act(world); }
  std::string name() const override { return policy_->name(); }
  double alignment(const sim::World& world) override { return policy_->alignment(world); }
  std::vector<float> goal_representation(const sim::World& goal) override {
    return policy_->goal_representation(goal);
  }
  std::vector<float> state_representation(const sim::World& world) override {
    return policy_->state_representation(world);
  }
  std::vector<float> instruction_representation(const std::string& instruction) override {
    return policy_->instruction_representation(instruction);
  }
  nlohmann::json plan() const override { return plan_json(*policy_); }

 private:
  std::unique_ptr<policy::Policy> policy_;
  Description description_;
};

}  // namespace

void DrivingPolicy::condition_on_goal_image(const sim::Image&, const sim::Proprio&) {
  throw std::invalid_argument("policy '" + description().id + "' does not take goal images");
}

std::unique_ptr<DrivingPolicy> local_policy(std::unique_ptr<policy::Policy> loaded) {
  return std::make_unique<LocalPolicy>(std::move(loaded));
}

}  // namespace tra::station
