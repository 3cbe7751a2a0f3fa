// The session's face (the thread, the command queue) and its loop: commands, control steps, the
// watchdog, the observations recorded, and the snapshots and status viewers get.

#include "live/session.h"

#include <chrono>
#include <cstdio>
#include <deque>
#include <mutex>
#include <thread>

#include "base/clock.h"
#include "base/utf8.h"
#include "live/session_impl.h"
#include "sim/base/error.h"
#include "sim/episodes/object_state.h"
#include "sim/scene/scene.h"
#include "sim/tasks/progress_json.h"

namespace tra::station {

namespace {

using nlohmann::json;
using session_detail::error_event;

// a snapshot for the live view every this many physics substeps (20 ms of simulated time)
constexpr int kSubstepsPerSnapshot = 10;
// a teleop command keeps the arm moving this long; held keys resend every 100 ms
constexpr auto kTeleopFresh = std::chrono::milliseconds(300);
constexpr auto kStatusPeriod = std::chrono::milliseconds(200);
// while idle the live view still gets the state this often, for viewers that just joined
constexpr auto kIdleSnapshotPeriod = std::chrono::milliseconds(500);
// commands waiting for the simulation thread; past it a command is refused, not queued
constexpr std::size_t kMaxQueuedCommands = 256;

std::vector<std::uint8_t> sub_goal_flags(const sim::TaskProgress& progress) {
  std::vector<std::uint8_t> flags;
  for (const sim::SubGoal& g : progress.sub_goals) flags.push_back(g.met ? 1 : 0);
  return flags;
}

struct ModelDeleter {
  void operator()(const mjModel* m) const { mj_deleteModel(const_cast<mjModel*>(m)); }
};

}  // namespace

namespace session_detail {

std::string error_event(const std::string& message, const std::string& command) {
  return json_text(json{{"type", "error"},
                        {"message", message},
                        {"command", command.empty() ? json(nullptr) : json(command)}});
}

}  // namespace session_detail

Session::Impl::Impl(SessionOptions o, LiveView& lv, Recorder& r, GoalGallery& g, EpisodeIndex& i,
                    SessionLinks links, PolicyList loaded)
    : options(std::move(o)),
      live_view(lv),
      recorder(r),
      goals(g),
      index(i),
      events(std::move(links.events)),
      viewer_count(std::move(links.viewer_count)),
      recording_problem(std::move(links.recording_problem)),
      policies(std::move(loaded)) {
  if (options.video != "hq" && options.video != "policy") {
    throw sim::InputError("video '" + options.video + "': expected hq or policy");
  }
  seed = options.first_seed;
  load_scene(options.scene);
  world->reset(seed, task().start);
  reset_live_monitor();
}

const sim::Task& Session::Impl::task() const { return tasks.at(task_index); }

void Session::Impl::load_scene(const std::string& name) {
  sim::Scene scene = sim::load_scene(name);
  std::vector<sim::Task> scene_tasks = sim::load_tasks(scene);
  if (scene_tasks.empty()) throw sim::InputError("scene '" + name + "' has no tasks");
  sim::WorldOptions world_options;
  world_options.physics = options.physics;
  sim::World next(std::move(scene), world_options);
  observation_renderer.reset();
  world.emplace(std::move(next));
  tasks = std::move(scene_tasks);
  task_index = 0;
  render_model = std::shared_ptr<const mjModel>(mj_copyModel(nullptr, world->model()),
                                                ModelDeleter{});
  std::lock_guard lock(mutex);
  scene_name = name;
}

void Session::Impl::reset_live_monitor() {
  live_monitor.emplace(task(), *world);
  live_progress = live_monitor->update(*world);
  live_progress_stale = false;
}

void Session::Impl::run() {
  publish_snapshot();
  for (;;) {
    std::deque<SessionCommand> batch;
    {
      std::unique_lock lock(mutex);
      if (commands.empty() && !stopping && !wants_to_step()) {
        wake.wait_for(lock, std::chrono::milliseconds(50));
      }
      if (stopping) break;
      batch.swap(commands);
    }
    try {
      for (SessionCommand& command : batch) handle(command);
      advance();
      check_watchdog();
      const auto now = Clock::now();
      if (now - last_snapshot > kIdleSnapshotPeriod) publish_snapshot();
      if (now - last_status > kStatusPeriod) send_status();
    } catch (const std::exception& e) {
      // nothing the operator sends may stop the loop: a driven episode ends with the error
      // recorded (it would fail again at every step), and the loop carries on
      if (episode && episode->driven()) {
        fail_episode("the station failed: " + std::string(e.what()));
      } else {
        events(0, error_event(e.what(), ""));
      }
      std::this_thread::sleep_for(std::chrono::milliseconds(200));
    }
  }
  if (episode) end_episode("stopped");
}

// ends the running episode as `error`, with the message recorded and sent to every viewer
void Session::Impl::fail_episode(const std::string& message, const std::string& reason) {
  events(0, error_event(message, ""));
  episode->record.summary.error = message;
  end_episode(reason);
}

double Session::Impl::stall_limit_s(const Episode& e) const {
  const SessionOptions::Watchdog& w = options.watchdog;
  if (e.driver_kind == "teleop") return w.teleop_s;
  if (e.driver_kind == "expert") return w.expert_s;
  return w.policy_s;
}

// an episode with no control step for its driver's limit ends as `stalled`, recorded
void Session::Impl::check_watchdog() {
  if (!episode) return;
  const double limit = stall_limit_s(*episode);
  const double idle = std::chrono::duration<double>(Clock::now() - episode->last_step_at).count();
  if (limit <= 0 || idle < limit) return;
  char text[160];
  std::snprintf(text, sizeof text, "stalled: no control step for %.1f s (the %s limit is %.1f s)",
                idle, episode->driver_kind.c_str(), limit);
  fail_episode(text, "stalled");
}

bool Session::Impl::teleop_fresh() const {
  return teleop_active && Clock::now() - teleop_time < kTeleopFresh;
}

bool Session::Impl::wants_to_step() const {
  if (episode && episode->policy && episode->policy->pending) {
    return policy_steps_done >= episode->policy_ticket;  // (under mutex) the step is ready
  }
  return (episode && episode->driven()) || teleop_fresh() || (!options.autorun.empty());
}

void Session::Impl::advance() {
  // autorun waits while its episodes could not be saved, and goes on once they can
  if (!episode && options.autorun == "expert" && why_not_saved().empty()) start_autorun_episode();
  if (episode && episode->policy) {
    advance_policy_episode();
  } else if (episode && episode->driver) {
    sim::Action action;
    try {
      action = episode->driver->act(*world);
    } catch (const std::exception& e) {
      // a driver that fails ends its episode, not the session
      return fail_episode("the " + episode->driver_kind + " failed: " + e.what());
    }
    if (episode->driver->finished()) return end_episode("finished");
    control_step(action);
  } else if (teleop_fresh()) {
    applied_seq = teleop_seq;
    control_step(teleop_action);
  }
}

// a physics step that overran the watchdog's limit, thrown between substeps
struct Session::Impl::SlowPhysics : std::runtime_error {
  using std::runtime_error::runtime_error;
};

void Session::Impl::control_step(const sim::Action& action) {
  const auto step_start = Clock::now();
  const double dt = world->model()->opt.timestep;
  const double physics_limit_s = options.watchdog.physics_step_s;
  try {
    world->step(action, [&](int substep) {
      if (episode && episode->review) episode->review->after_substep(*world, substep);
      // the wall time beyond what pacing to real time accounts for
      const double paced_s = options.speed > 0 ? substep * dt / options.speed : 0.0;
      const double spent_s =
          std::chrono::duration<double>(Clock::now() - step_start).count() - paced_s;
      if (physics_limit_s > 0 && spent_s > physics_limit_s) {
        char text[160];
        std::snprintf(text, sizeof text,
                      "stalled: a control step's physics took over %.1f s by substep %d (the "
                      "physics limit is %.1f s)",
                      spent_s, substep, physics_limit_s);
        throw SlowPhysics(text);
      }
      if (substep % kSubstepsPerSnapshot != 0) return;
      if (options.speed > 0) {
        std::this_thread::sleep_until(
            step_start + std::chrono::duration_cast<Clock::duration>(
                             std::chrono::duration<double>(substep * dt / options.speed)));
      }
      publish_snapshot();
    });
  } catch (const std::exception& e) {
    // a diverging or stalled simulation, or an action the world refuses: the episode ends
    // with the error recorded, and a world stopped mid-step starts over
    const bool stalled = dynamic_cast<const SlowPhysics*>(&e) != nullptr;
    const bool refused = dynamic_cast<const sim::InputError*>(&e) != nullptr;
    if (episode) {
      fail_episode(refused ? "the action was refused: " + std::string(e.what()) : e.what(),
                   stalled ? "stalled" : "error");
    } else {
      events(0, error_event(e.what(), ""));
    }
    if (refused) return;  // refused before anything moved
    world->reset(seed, task().start);
    reset_live_monitor();
    return;
  }
  gripper_command = action[6];
  live_progress_stale = true;
  if (!episode) return;

  Episode& e = *episode;
  e.last_step_at = Clock::now();
  if (e.scored) e.progress = e.monitor->update(*world);
  sim::EpisodeRecord& r = e.record;
  r.actions.push_back(action);
  r.step_wall_s.push_back(std::chrono::duration<double>(Clock::now() - step_start).count());
  observe(r, e.progress);
  const int steps = static_cast<int>(r.actions.size());
  if (e.driven() && e.progress.success) return end_episode("success");
  if (steps >= e.step_limit) return end_episode("step_limit");
}

// appends the current state, proprio, sub-goals and recorded camera frames
void Session::Impl::observe(sim::EpisodeRecord& r, const sim::TaskProgress& progress) {
  r.states.push_back(world->save_state());
  r.proprio.push_back(world->proprio());
  r.object_states.push_back(sim::object_state(*world));
  r.sub_goals_met.push_back(sub_goal_flags(progress));
  for (const char* camera : kLiveCameras) {
    r.frames[camera].push_back(render_observation(camera));
  }
}

sim::Renderer& Session::Impl::renderer_for_observations() {
  if (!observation_renderer) {
    // it draws the recorded frames and the review video, each at its own size
    const ReviewVideoOptions review;
    sim::RendererOptions sized = options.renderer;
    sized.fit_image(options.record_width, options.record_height)
        .fit_image(review.width, review.height);
    observation_renderer = std::make_unique<sim::Renderer>(world->model(), sized);
  }
  return *observation_renderer;
}

sim::Image Session::Impl::render_observation(const char* camera) {
  return renderer_for_observations().render(world->data(), camera, options.record_width,
                                        options.record_height);
}

void Session::Impl::publish_snapshot() {
  last_snapshot = Clock::now();
  const mjModel* m = world->model();
  const mjData* d = world->data();
  StateSnapshot s;
  s.model = render_model;
  s.qpos.assign(d->qpos, d->qpos + m->nq);
  s.mocap_pos.assign(d->mocap_pos, d->mocap_pos + 3 * m->nmocap);
  s.mocap_quat.assign(d->mocap_quat, d->mocap_quat + 4 * m->nmocap);
  s.time_s = d->time;
  s.step = episode ? static_cast<int>(episode->record.actions.size()) : world->step_index();
  const Eigen::Vector3d ee = world->ee_position();
  s.ee_m = {ee.x(), ee.y(), ee.z()};
  s.gripper = world->gripper_opening();
  s.cmd_seq = applied_seq;
  s.captured_ms = wall_clock_ms();
  live_view.publish(std::move(s));
}

void Session::Impl::send_status() {
  last_status = Clock::now();
  if (!episode && live_progress_stale) {
    live_progress = live_monitor->update(*world);
    live_progress_stale = false;
  }
  const Eigen::Vector3d ee = world->ee_position();
  json status = {
      {"type", "status"},
      {"scene", world->scene().name},
      {"task", task().id},
      {"seed", seed},
      {"step", world->step_index()},
      {"time_s", world->time_s()},
      {"mode", episode ? episode->driver_kind : (teleop_fresh() ? "teleop" : "idle")},
      {"ee", {ee.x(), ee.y(), ee.z()}},
      {"gripper", world->gripper_opening()},
      {"render_fps", live_view.fps()},
      {"viewers", viewer_count ? viewer_count() : 0},
      {"episode", nullptr},
      {"progress", episode ? episode->progress : live_progress}};
  const std::string not_saved = why_not_saved();
  status["recording_problem"] = not_saved.empty() ? json(nullptr) : json(not_saved);
  if (episode) {
    const sim::EpisodeSummary& s = episode->record.summary;
    status["episode"] = {
        {"driver", s.driver},
        {"kind", s.kind},
        {"task", s.task},
        {"instruction", s.instruction},
        {"step", episode->record.actions.size()},
        {"step_limit", episode->step_limit},
        {"goal", episode->record.goal_image.has_value()},
        {"scored", episode->scored},
        {"from_here", s.start.from_here},
        {"policy", episode->policy ? episode->policy->telemetry() : json(nullptr)}};
  }
  events(0, json_text(status));
}

Session::Session(SessionOptions options, LiveView& live_view, Recorder& recorder,
                 GoalGallery& goals, EpisodeIndex& index, SessionLinks links, PolicyList policies)
    : impl_(std::make_unique<Impl>(std::move(options), live_view, recorder, goals, index,
                                   std::move(links), std::move(policies))) {
  impl_->thread = std::thread([this] { impl_->run(); });
}

Session::~Session() {
  {
    std::lock_guard lock(impl_->mutex);
    impl_->stopping = true;
  }
  impl_->wake.notify_all();
  impl_->thread.join();
}

bool Session::submit(SessionCommand command) {
  {
    std::lock_guard lock(impl_->mutex);
    std::deque<SessionCommand>& queue = impl_->commands;
    const auto is_teleop = [](const SessionCommand& c) {
      return c.message.is_object() && c.message.value("type", "") == "teleop";
    };
    // a teleop command replaces one still queued from the same viewer: only the newest of a
    // batch would act anyway
    if (is_teleop(command) && !queue.empty() && is_teleop(queue.back()) &&
        queue.back().viewer == command.viewer) {
      queue.back() = std::move(command);
    } else if (queue.size() >= kMaxQueuedCommands) {
      return false;
    } else {
      queue.push_back(std::move(command));
    }
  }
  impl_->wake.notify_one();
  return true;
}

std::string Session::scene() const {
  std::lock_guard lock(impl_->mutex);
  return impl_->scene_name;
}

int Session::episodes_started() const { return impl_->started.load(); }

}  // namespace tra::station
