// Policy episodes: what a policy's steps compute and report, and the session's part in them:
// choosing the policy and its conditioning, the goal states, and a step on the policy thread.

#include "live/policy_episode.h"

#include <algorithm>
#include <cctype>
#include <chrono>
#include <cmath>
#include <future>
#include <limits>
#include <mutex>
#include <utility>

#include "live/session_impl.h"
#include "live/ws_command.h"
#include "sim/base/error.h"
#include "sim/episodes/episode.h"
#include "sim/scene/scene.h"

namespace tra::station {

namespace {

using Clock = std::chrono::steady_clock;
using nlohmann::json;

double milliseconds_since(Clock::time_point began) {
  return std::chrono::duration<double, std::milli>(Clock::now() - began).count();
}

json finite_or_null(double value) { return std::isfinite(value) ? json(value) : json(nullptr); }

// typed instructions match a task's without regard to case, spacing or a final full stop
std::string normalised_instruction(const std::string& text) {
  std::string out;
  bool space = false;
  for (const char c : text) {
    if (std::isspace(static_cast<unsigned char>(c))) {
      space = !out.empty();
      continue;
    }
    if (space) out.push_back(' ');
    space = false;
    out.push_back(static_cast<char>(std::tolower(static_cast<unsigned char>(c))));
  }
  while (!out.empty() && (out.back() == '.' || out.back() == '!')) out.pop_back();
  return out;
}

PolicyStep infer_step(DrivingPolicy& policy, const std::vector<GoalRepresentation>& gallery,
                      const sim::World& world) {
  PolicyStep step;
  const auto began = Clock::now();
  step.action = policy.act(world);
  step.inference_ms = milliseconds_since(began);
  step.plan = policy.plan();
  const auto telemetry_began = Clock::now();
  step.alignment = policy.alignment(world);
  if (!gallery.empty()) {
    const std::vector<float> phi = policy.state_representation(world);
    double best = -std::numeric_limits<double>::infinity();
    for (const GoalRepresentation& goal : gallery) {
      if (goal.psi.size() != phi.size()) continue;
      double dot = 0;
      for (std::size_t i = 0; i < phi.size(); ++i) dot += static_cast<double>(phi[i]) * goal.psi[i];
      if (dot > best) {
        best = dot;
        step.nearest_goal = goal.task;
      }
    }
    step.nearest_similarity = best;
  }
  step.telemetry_ms = milliseconds_since(telemetry_began);
  return step;
}

}  // namespace

void PolicyDriver::record(const PolicyStep& step) {
  last_inference_ms_ = step.inference_ms;
  total_inference_ms_ += step.inference_ms;
  max_inference_ms_ = std::max(max_inference_ms_, step.inference_ms);
  ++inferences_;
  alignment_.push_back(step.alignment);
  if (!step.nearest_goal.empty()) {
    nearest_goal_ = step.nearest_goal;
    nearest_similarity_ = step.nearest_similarity;
  }
  last_telemetry_ms_ = step.telemetry_ms;
  plan_ = step.plan;
}

json PolicyDriver::telemetry() const {
  json alignment = json::array();
  for (const double a : alignment_) alignment.push_back(finite_or_null(a));
  return {{"checkpoint", checkpoint()},
          {"method", policy_.description().method},
          {"conditioning", conditioning_},
          {"goal_task", goal_task_.empty() ? json(nullptr) : json(goal_task_)},
          {"inference_ms", inferences_ ? json(last_inference_ms_) : json(nullptr)},
          {"mean_inference_ms", inferences_ ? json(mean_inference_ms()) : json(nullptr)},
          {"max_inference_ms", inferences_ ? json(max_inference_ms_) : json(nullptr)},
          {"telemetry_ms", inferences_ ? json(last_telemetry_ms_) : json(nullptr)},
          {"alignment", alignment},
          {"nearest_goal", nearest_goal_.empty() ? json(nullptr) : json(nearest_goal_)},
          {"nearest_goal_similarity", finite_or_null(nearest_similarity_)},
          {"gallery_goals", gallery_->size()},
          {"plan", plan_}};
}

json PolicyDriver::summary() const {
  return {{"checkpoint", checkpoint()},
          {"conditioning", conditioning_},
          {"goal_task", goal_task_.empty() ? json(nullptr) : json(goal_task_)},
          {"inferences", inferences_},
          {"mean_inference_ms", inferences_ ? json(mean_inference_ms()) : json(nullptr)},
          {"max_inference_ms", inferences_ ? json(max_inference_ms_) : json(nullptr)},
          {"plan", plan_}};
}

// counts a policy-thread step as done when it ends, thrown or not, and wakes the loop
struct Session::Impl::FinishedStepNotice {
  Impl& impl;
  ~FinishedStepNotice() {
    {
      std::lock_guard lock(impl.mutex);
      ++impl.policy_steps_done;
    }
    impl.wake.notify_all();
  }
};

// Hands the policy thread the state to act on, or, once it has answered, steps with its action.
// In between the loop serves commands and the live view.
void Session::Impl::advance_policy_episode() {
  PolicyDriver& driver = *episode->policy;
  if (!driver.pending) {
    episode->policy_ticket = ++policy_steps_submitted;
    driver.pending =
        policy_thread.submit([this, &policy = driver.policy(), gallery = driver.gallery(),
                              prepare = std::exchange(driver.prepare, nullptr),
                              state = world->save_state(), scene = world->scene().name] {
          const FinishedStepNotice notice{*this};
          if (prepare) prepare(policy, policy_world);
          if (!policy_world || policy_world->scene().name != scene) {
            policy_world.reset();
            policy_world.emplace(sim::load_scene(scene));
          }
          policy_world->restore_state(state);
          return infer_step(policy, *gallery, *policy_world);
        });
    return;
  }
  {
    std::lock_guard lock(mutex);
    if (policy_steps_done < episode->policy_ticket) return;
  }
  PolicyStep step;
  // taken out first, so that whatever happens next no stale future is asked twice
  std::future<PolicyStep> finished = std::move(*driver.pending);
  driver.pending.reset();
  try {
    step = finished.get();  // finished, or within microseconds of it
  } catch (const std::exception& e) {
    // a policy that fails (a non-finite action, a server that hangs) ends its episode, not the
    // session
    return fail_episode("the policy failed: " + std::string(e.what()));
  }
  driver.record(step);
  control_step(step.action);
}

DrivingPolicy& Session::Impl::find_policy(const std::string& id) {
  if (policies.empty()) {
    throw sim::InputError(
        "no policy is loaded: start the station with --policy CHECKPOINT to run one");
  }
  std::string known;
  for (const auto& p : policies) {
    if (p->description().id == id) return *p;
    known += (known.empty() ? "" : ", ") + p->description().id;
  }
  if (id.empty()) {
    throw sim::InputError("'policy' is required: name a checkpoint (" + known + ")");
  }
  throw sim::InputError("no policy '" + id + "' is loaded (loaded: " + known + ")");
}

// the task whose instruction or paraphrase the text is, the selected task first
std::optional<std::size_t> Session::Impl::task_of_instruction(const std::string& text) const {
  const std::string wanted = normalised_instruction(text);
  auto says = [&](const sim::Task& t) {
    if (normalised_instruction(t.instruction) == wanted) return true;
    return std::any_of(t.paraphrases.begin(), t.paraphrases.end(),
                       [&](const std::string& p) { return normalised_instruction(p) == wanted; });
  };
  if (says(task())) return task_index;
  for (std::size_t i = 0; i < tasks.size(); ++i) {
    if (says(tasks[i])) return i;
  }
  return std::nullopt;
}

// leaves the scratch world where the scripted expert ends `goal_task` from `from_seed`
sim::EpisodeResult Session::Impl::reach_goal(const sim::Task& goal_task, std::uint64_t from_seed) {
  if (!scratch || scratch->scene().name != world->scene().name) {
    scratch_renderer.reset();  // it draws the old world's model
    scratch.reset();
    scratch.emplace(sim::load_scene(world->scene().name));
  }
  return sim::run_expert_episode(*scratch, goal_task, from_seed, /*record=*/false);
}

sim::Image Session::Impl::render_scratch() {
  if (!scratch_renderer) {
    scratch_renderer = std::make_unique<sim::Renderer>(
        scratch->model(),
        sim::RendererOptions(options.renderer).fit_image(options.record_width,
                                                         options.record_height));
  }
  return scratch_renderer->render(scratch->data(), "over_shoulder", options.record_width,
                                  options.record_height);
}

void Session::Impl::start_policy_episode(const json& m, const std::string& typed_instruction,
                                         int viewer) {
  // validate everything before the (slower) goal states are computed (start() has found no
  // episode running)
  DrivingPolicy& chosen = find_policy(
      string_or(m, "policy", policies.size() == 1 ? policies.front()->description().id : ""));
  const DrivingPolicy::Description& info = chosen.description();
  if (!info.scene.empty() && info.scene != world->scene().name) {
    throw sim::InputError("policy '" + info.id + "' was trained on scene '" + info.scene +
                          "', and the station is on scene '" + world->scene().name +
                          "': reset to scene '" + info.scene + "' first");
  }
  const std::string& method_name = info.method;
  const std::string conditioning =
      string_or(m, "conditioning", info.language ? "language" : "goal");
  if (conditioning != "language" && conditioning != "goal") {
    throw sim::InputError("'conditioning' must be language or goal, not '" + conditioning + "'");
  }
  if (conditioning == "language" && !info.language) {
    throw sim::InputError("policy '" + info.id + "' (" + method_name +
                          ") takes goals, not instructions: use conditioning 'goal'");
  }
  if (conditioning == "goal" && !info.goals) {
    throw sim::InputError("policy '" + info.id + "' (" + method_name +
                          ") takes instructions, not goals: use conditioning 'language'");
  }
  std::string goal_task_id = string_or(m, "goal_task", "");
  if (const auto g = m.find("goal"); g != m.end() && !g->is_null()) {
    // a state-mode policy's goal is a state: a task's, not an image
    const bool task_goal = g->is_object() && string_or(*g, "source", "") == "task";
    if (conditioning != "goal" || !task_goal) {
      throw sim::InputError(
          "a policy episode takes no goal image: condition on a task's goal state with "
          "\"conditioning\": \"goal\" and \"goal_task\"");
    }
    if (goal_task_id.empty()) {
      goal_task_id = string_or(*g, "id", "");
      if (goal_task_id.rfind("task:", 0) == 0) goal_task_id = goal_task_id.substr(5);
    }
  }
  std::optional<StartChoice> choice;
  std::string instruction;
  if (conditioning == "language") {
    if (!goal_task_id.empty()) {
      throw sim::InputError("'goal_task' goes with conditioning 'goal', not 'language'");
    }
    choice = choose_start(m, typed_instruction, std::nullopt, viewer);
    if (!choice) return;  // the viewer is asked which task the sentence is
    instruction = typed_instruction.empty() ? tasks[choice->task].instruction : typed_instruction;
  } else {
    if (goal_task_id.empty()) goal_task_id = task().id;
    choice = choose_start(m, "", find_task_index(goal_task_id), viewer);
    // the instruction labels the episode; the policy never reads it
    instruction = typed_instruction.empty() ? tasks[choice->task].instruction : typed_instruction;
  }
  const std::size_t episode_task = choice->task;
  begin(*choice);  // the goal states below come from the seed it starts from

  // goal states from the live seed: the conditioning's, and every task's for the gallery
  // goal nearest phi(s) (only policies with phi, all of them in this process)
  const bool has_phi = info.alignment;
  std::vector<GoalRepresentation> gallery;
  std::optional<sim::Image> goal_image;
  std::function<void(DrivingPolicy&, std::optional<sim::World>&)> condition;
  std::vector<std::size_t> order;
  if (conditioning == "goal") order.push_back(episode_task);
  for (std::size_t i = 0; has_phi && i < tasks.size(); ++i) {
    if (conditioning != "goal" || i != episode_task) order.push_back(i);
  }
  for (const std::size_t i : order) {
    const sim::EpisodeResult reached = reach_goal(tasks[i], seed);
    if (conditioning == "goal" && i == episode_task) {
      if (reached.error) {
        throw sim::InputError("goal_task '" + tasks[i].id +
                              "': the scripted expert found no goal state from seed " +
                              std::to_string(seed) + ": " + *reached.error);
      }
      // the goal world is copied for the policy thread, where the conditioning runs later
      condition = [goal = scratch->save_state(), scene = world->scene().name](
                      DrivingPolicy& policy, std::optional<sim::World>& goal_world) {
        if (!goal_world || goal_world->scene().name != scene) {
          goal_world.reset();
          goal_world.emplace(sim::load_scene(scene));
        }
        goal_world->restore_state(goal);
        policy.condition_on_goal(*goal_world);
      };
      goal_image = render_scratch();
    }
    if (has_phi && !reached.error) {
      gallery.push_back(
          {tasks[i].id, policy_thread.run([&] { return chosen.goal_representation(*scratch); })});
    }
  }
  if (conditioning == "language") {
    condition = [instruction](DrivingPolicy& policy, std::optional<sim::World>&) {
      policy.condition_on_instruction(instruction);
    };
  }

  auto driver = std::make_unique<PolicyDriver>(
      chosen, conditioning, conditioning == "goal" ? goal_task_id : "", std::move(gallery));
  driver->prepare = std::move(condition);
  start_episode("policy", instruction, std::move(goal_image), *choice, std::move(driver));
}

}  // namespace tra::station
