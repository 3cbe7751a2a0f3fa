// Starting and ending the session's episodes: teleop demos, the expert's, autorun's, and the
// demo commands (save, discard, rerecord); policy episodes start in policy_episode.cc.

#include "live/session_impl.h"

#include <chrono>

#include "base/utf8.h"
#include "sim/base/error.h"
#include "sim/episodes/episode.h"
#include "sim/tasks/expert.h"

namespace tra::station {

namespace {

using nlohmann::json;

}  // namespace

std::string Session::Impl::why_not_saved() const {
  return recording_problem ? recording_problem() : "";
}

// `policy` drives a policy episode (start_policy_episode prepares it); the world is where
// `choice` starts it (begin())
void Session::Impl::start_episode(const std::string& driver_kind, const std::string& instruction,
                                  std::optional<sim::Image> goal, const StartChoice& choice,
                                  std::unique_ptr<PolicyDriver> policy) {
  if (episode) throw sim::InputError("an episode is already running; stop it first");
  if (const std::string why = why_not_saved(); !why.empty()) {
    throw sim::InputError("not started, since it could not be saved: " + why);
  }
  Episode e;
  e.driver_kind = driver_kind;
  if (driver_kind == "expert") {
    e.driver = std::make_unique<sim::ScriptedExpert>(task().expert);
  } else if (driver_kind == "policy") {
    if (!policy) throw sim::InputError("a policy episode needs a policy");
    e.policy = std::move(policy);
  } else if (driver_kind != "teleop") {
    throw sim::InputError("unknown driver '" + driver_kind +
                          "' (expected teleop, expert or policy)");
  }
  e.monitor.emplace(task(), *world);
  e.scored = choice.scored;
  e.progress = e.scored ? e.monitor->update(*world) : sim::TaskProgress{};
  e.seed = seed;
  e.step_limit = task().step_limit;
  e.started = Clock::now();
  e.last_step_at = e.started;
  sim::EpisodeSummary& s = e.record.summary;
  const auto started_at = std::chrono::system_clock::now();
  s.id = sim::make_episode_id(started_at, world->scene().name, task().id, seed);
  s.scene = world->scene().name;
  s.task = task().id;
  s.instruction = instruction.empty() ? task().instruction : instruction;
  s.driver = e.driver ? e.driver->name() : (e.policy ? e.policy->name() : "teleop");
  s.checkpoint = e.policy ? e.policy->checkpoint() : "";
  s.conditioning = e.policy ? e.policy->conditioning() : "";
  s.kind = driver_kind == "teleop" ? "demo" : "eval";
  s.seed = seed;
  s.scored = choice.scored;
  s.start.from_here = choice.from_here;
  s.started_at = sim::format_utc_timestamp(started_at);
  s.cameras.assign(kLiveCameras.begin(), kLiveCameras.end());
  s.frame_width = options.record_width;
  s.frame_height = options.record_height;
  s.control_hz = world->options().control_hz;
  s.physics = sim::to_string(world->options().physics);
  e.record.goal_image = std::move(goal);
  s.has_goal_image = e.record.goal_image.has_value();
  const bool has_goal_task = e.policy && !e.policy->goal_task().empty();
  const json started_json = {
      {"type", "episode_started"},
      {"driver", s.driver},
      {"kind", s.kind},
      {"task", s.task},
      {"instruction", s.instruction},
      {"seed", s.seed},
      {"scored", s.scored},
      {"from_here", s.start.from_here},
      {"checkpoint", e.policy ? json(s.checkpoint) : json(nullptr)},
      {"conditioning", e.policy ? json(e.policy->conditioning()) : json(nullptr)},
      {"goal_task", has_goal_task ? json(e.policy->goal_task()) : json(nullptr)}};
  const std::string started_event = json_text(started_json);
  if (options.video == "hq") {
    e.review = std::make_unique<ReviewVideoCapture>(ReviewVideoOptions{},
                                                    renderer_for_observations(), *world);
    e.review->capture(*world);
  }
  episode = std::move(e);
  teleop_active = false;
  observe(episode->record, episode->progress);
  started.fetch_add(1);
  events(0, started_event);
}

void Session::Impl::end_episode(const std::string& reason) {
  Episode e = std::move(*episode);
  episode.reset();
  // a call still running for it (a remote request that hangs) gives up, so that the policy
  // thread is free for the next episode; its answer, if any, is dropped with the future
  if (e.policy && e.policy->pending) e.policy->policy().interrupt();
  teleop_active = false;
  sim::EpisodeSummary& s = e.record.summary;
  s.steps = static_cast<int>(e.record.actions.size());
  s.progress = e.progress;
  s.wall_s = std::chrono::duration<double>(Clock::now() - e.started).count();
  if (e.policy && !e.policy->plan().is_null()) s.plan = e.policy->plan().dump();
  const bool saved = reason != "discarded";
  events(0, json_text(json{{"type", "episode_ended"},
                           {"reason", reason},
                           {"saved", saved},
                           {"id", saved ? json(s.id) : json(nullptr)},
                           {"driver", s.driver},
                           {"task", s.task},
                           {"instruction", s.instruction},
                           {"scored", s.scored},
                           {"from_here", s.start.from_here},
                           {"success", s.scored ? json(s.progress.success) : json(nullptr)},
                           {"partial", s.scored ? json(s.progress.partial) : json(nullptr)},
                           {"steps", s.steps},
                           {"error", s.error ? json(*s.error) : json(nullptr)},
                           {"policy", e.policy ? e.policy->summary() : json(nullptr)}}));
  if (saved) recorder.submit(std::move(e.record), e.review ? e.review->take() : EpisodeVideo{});
  live_progress_stale = true;
}

void Session::Impl::start_autorun_episode() {
  std::vector<std::size_t> single_step;
  for (std::size_t i = 0; i < tasks.size(); ++i) {
    if (!tasks[i].compositional) single_step.push_back(i);
  }
  task_index = single_step[autorun_task++ % single_step.size()];
  ++seed;
  world->reset(seed, task().start);
  reset_live_monitor();
  start_episode("expert", "", std::nullopt, StartChoice{task_index, true, false, seed});
}

void Session::Impl::demo_command(const std::string& type) {
  if (!episode || episode->driver_kind != "teleop") {
    throw sim::InputError("no teleop demo is being recorded");
  }
  if (type == "save_demo") return end_episode("stopped");
  const std::uint64_t demo_seed = episode->seed;
  const std::string instruction = episode->record.summary.instruction;
  std::optional<sim::Image> goal = episode->record.goal_image;
  // the same demo again: its task, score and seed, from the start of that seed
  const StartChoice again{task_index, episode->scored, false, demo_seed};
  end_episode("discarded");
  if (type == "rerecord_demo") {
    begin(again);
    start_episode("teleop", instruction, std::move(goal), again);
  }
}

}  // namespace tra::station
