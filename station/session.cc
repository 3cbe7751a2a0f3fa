#include "session.h"

#include <algorithm>
#include <atomic>
#include <cctype>
#include <chrono>
#include <cmath>
#include <condition_variable>
#include <cstdio>
#include <deque>
#include <future>
#include <limits>
#include <mutex>
#include <thread>

#include "clock.h"
#include "goal_gallery.h"
#include "policy/config.h"
#include "policy_thread.h"
#include "review_video.h"
#include "sim/error.h"
#include "sim/expert.h"
#include "sim/object_state.h"
#include "sim/progress_json.h"
#include "sim/scene.h"
#include "sim/task.h"
#include "sim/world.h"
#include "utf8.h"
#include "ws_command.h"

namespace tra::station {

namespace {

using Clock = std::chrono::steady_clock;
using nlohmann::json;

// a snapshot for the live view every this many physics substeps (20 ms of simulated time)
constexpr int kSubstepsPerSnapshot = 10;
// a teleop command keeps the arm moving this long; held keys resend every 100 ms
constexpr auto kTeleopFresh = std::chrono::milliseconds(300);
constexpr auto kStatusPeriod = std::chrono::milliseconds(200);
// while idle the live view still gets the state this often, for viewers that just joined
constexpr auto kIdleSnapshotPeriod = std::chrono::milliseconds(500);
// commands waiting for the simulation thread; past it a command is refused, not queued
constexpr std::size_t kMaxQueuedCommands = 256;

std::string error_event(const std::string& message, const std::string& command) {
  return json_text(json{{"type", "error"},
                        {"message", message},
                        {"command", command.empty() ? json(nullptr) : json(command)}});
}

std::vector<std::uint8_t> sub_goal_flags(const sim::TaskProgress& progress) {
  std::vector<std::uint8_t> flags;
  for (const sim::SubGoal& g : progress.sub_goals) flags.push_back(g.met ? 1 : 0);
  return flags;
}

struct ModelDeleter {
  void operator()(const mjModel* m) const { mj_deleteModel(const_cast<mjModel*>(m)); }
};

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
};

PolicyStep infer_step(DrivingPolicy& policy, const std::vector<GoalRepresentation>& gallery,
                      const sim::World& world) {
  PolicyStep step;
  const auto began = Clock::now();
  step.action = policy.act(world);
  step.inference_ms = milliseconds_since(began);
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

  void record(const PolicyStep& step) {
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
  }

  // what status.episode.policy says (API.md)
  json telemetry() const {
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
            {"gallery_goals", gallery_->size()}};
  }
  // what episode_ended says of the policy
  json summary() const {
    return {{"checkpoint", checkpoint()},
            {"conditioning", conditioning_},
            {"goal_task", goal_task_.empty() ? json(nullptr) : json(goal_task_)},
            {"inferences", inferences_},
            {"mean_inference_ms", inferences_ ? json(mean_inference_ms()) : json(nullptr)},
            {"max_inference_ms", inferences_ ? json(max_inference_ms_) : json(nullptr)}};
  }

 private:
  double mean_inference_ms() const { return total_inference_ms_ / std::max(1, inferences_); }

  DrivingPolicy& policy_;
  std::string conditioning_, goal_task_;
  std::shared_ptr<const std::vector<GoalRepresentation>> gallery_;
  std::vector<double> alignment_;
  std::string nearest_goal_;
  double nearest_similarity_ = std::numeric_limits<double>::quiet_NaN();
  double last_inference_ms_ = 0, total_inference_ms_ = 0, max_inference_ms_ = 0;
  double last_telemetry_ms_ = 0;
  int inferences_ = 0;
};

}  // namespace

struct Session::Impl {
  SessionOptions options;
  LiveView& live_view;
  Recorder& recorder;
  GoalGallery& goals;
  EpisodeIndex& index;
  EventSink events;
  std::function<int()> viewer_count;
  std::function<std::string()> recording_problem;
  PolicyList policies;  // called on the policy thread only (their description() on any)

  // the command queue, shared with the network thread
  mutable std::mutex mutex;
  std::condition_variable wake;
  std::deque<SessionCommand> commands;
  bool stopping = false;
  std::uint64_t policy_steps_done = 0;  // policy-thread steps finished, in submission order
  std::string scene_name;  // guarded by mutex for scene()
  std::atomic<int> started{0};

  // everything below belongs to the simulation thread
  std::optional<sim::World> world;
  std::vector<sim::Task> tasks;
  std::size_t task_index = 0;
  std::uint64_t seed = 0;
  std::shared_ptr<const mjModel> render_model;
  std::unique_ptr<sim::Renderer> observation_renderer;
  std::optional<sim::TaskMonitor> live_monitor;
  sim::TaskProgress live_progress;
  bool live_progress_stale = true;
  // a world of the live scene for goal states (the expert's end from the live seed), and its
  // renderer for the goal image a goal-conditioned policy episode records
  std::optional<sim::World> scratch;
  std::unique_ptr<sim::Renderer> scratch_renderer;

  sim::Action teleop_action{0, 0, 0, 0, 0, 0, 1};
  std::int64_t teleop_seq = 0, applied_seq = 0;
  Clock::time_point teleop_time{};
  bool teleop_active = false;
  double gripper_command = 1.0;

  struct Episode {
    std::string driver_kind;  // "teleop", "expert", "policy"
    std::unique_ptr<sim::Driver> driver;
    std::optional<sim::TaskMonitor> monitor;
    sim::EpisodeRecord record;
    std::uint64_t seed = 0;
    int step_limit = 0;
    Clock::time_point started;
    sim::TaskProgress progress;
    std::unique_ptr<ReviewVideoCapture> review;  // the hq video, rendered as it runs
    std::unique_ptr<PolicyDriver> policy;  // when a policy drives (then `driver` is null)
    std::uint64_t policy_ticket = 0;       // the number of the step it waits for
    Clock::time_point last_step_at;        // its start, then its last control step (watchdog)
    bool driven() const { return driver || policy; }
  };
  std::optional<Episode> episode;
  std::size_t autorun_task = 0;

  Clock::time_point last_status{}, last_snapshot{};
  std::uint64_t policy_steps_submitted = 0;
  std::thread thread;

  // the live world's state as the policy thread reads it; touched on that thread only
  std::optional<sim::World> policy_world;
  // last, so that it stops (and no call of its can touch the rest) before anything else goes
  PolicyThread policy_thread;

  Impl(SessionOptions o, LiveView& lv, Recorder& r, GoalGallery& g, EpisodeIndex& i,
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

  const sim::Task& task() const { return tasks.at(task_index); }

  void load_scene(const std::string& name) {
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

  void reset_live_monitor() {
    live_monitor.emplace(task(), *world);
    live_progress = live_monitor->update(*world);
    live_progress_stale = false;
  }

  // --- the loop ---------------------------------------------------------------------------

  void run() {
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
  void fail_episode(const std::string& message, const std::string& reason = "error") {
    events(0, error_event(message, ""));
    episode->record.summary.error = message;
    end_episode(reason);
  }

  double stall_limit_s(const Episode& e) const {
    const SessionOptions::Watchdog& w = options.watchdog;
    if (e.driver_kind == "teleop") return w.teleop_s;
    if (e.driver_kind == "expert") return w.expert_s;
    return w.policy_s;
  }

  // an episode with no control step for its driver's limit ends as `stalled`, recorded
  void check_watchdog() {
    if (!episode) return;
    const double limit = stall_limit_s(*episode);
    const double idle = std::chrono::duration<double>(Clock::now() - episode->last_step_at).count();
    if (limit <= 0 || idle < limit) return;
    char text[160];
    std::snprintf(text, sizeof text, "stalled: no control step for %.1f s (the %s limit is %.1f s)",
                  idle, episode->driver_kind.c_str(), limit);
    fail_episode(text, "stalled");
  }

  bool teleop_fresh() const {
    return teleop_active && Clock::now() - teleop_time < kTeleopFresh;
  }

  bool wants_to_step() const {
    if (episode && episode->policy && episode->policy->pending) {
      return policy_steps_done >= episode->policy_ticket;  // (under mutex) the step is ready
    }
    return (episode && episode->driven()) || teleop_fresh() || (!options.autorun.empty());
  }

  void advance() {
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

  // Hands the policy thread the state to act on, or, once it has answered, steps with its action.
  // In between the loop serves commands and the live view.
  void advance_policy_episode() {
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

  // counts a policy-thread step as done when it ends, thrown or not, and wakes the loop
  struct FinishedStepNotice {
    Impl& impl;
    ~FinishedStepNotice() {
      {
        std::lock_guard lock(impl.mutex);
        ++impl.policy_steps_done;
      }
      impl.wake.notify_all();
    }
  };

  // a physics step that overran the watchdog's limit, thrown between substeps
  struct SlowPhysics : std::runtime_error {
    using std::runtime_error::runtime_error;
  };

  void control_step(const sim::Action& action) {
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
    e.progress = e.monitor->update(*world);
    sim::EpisodeRecord& r = e.record;
    r.actions.push_back(action);
    r.step_wall_s.push_back(std::chrono::duration<double>(Clock::now() - step_start).count());
    observe(r, e.progress);
    const int steps = static_cast<int>(r.actions.size());
    if (e.driven() && e.progress.success) return end_episode("success");
    if (steps >= e.step_limit) return end_episode("step_limit");
  }

  // appends the current state, proprio, sub-goals and recorded camera frames
  void observe(sim::EpisodeRecord& r, const sim::TaskProgress& progress) {
    r.states.push_back(world->save_state());
    r.proprio.push_back(world->proprio());
    r.object_states.push_back(sim::object_state(*world));
    r.sub_goals_met.push_back(sub_goal_flags(progress));
    for (const char* camera : kLiveCameras) {
      r.frames[camera].push_back(render_observation(camera));
    }
  }

  sim::Renderer& renderer_for_observations() {
    if (!observation_renderer) {
      observation_renderer = std::make_unique<sim::Renderer>(world->model(), options.renderer);
    }
    return *observation_renderer;
  }

  sim::Image render_observation(const char* camera) {
    return renderer_for_observations().render(world->data(), camera, options.record_width,
                                          options.record_height);
  }

  void publish_snapshot() {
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

  void send_status() {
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
          {"policy", episode->policy ? episode->policy->telemetry() : json(nullptr)}};
    }
    events(0, json_text(status));
  }

  // --- episodes ---------------------------------------------------------------------------

  std::string why_not_saved() const { return recording_problem ? recording_problem() : ""; }

  // `policy` drives a policy episode (start_policy_episode prepares it)
  void start_episode(const std::string& driver_kind, const std::string& instruction,
                     std::optional<sim::Image> goal,
                     std::unique_ptr<PolicyDriver> policy = nullptr) {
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
    e.progress = e.monitor->update(*world);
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
        {"checkpoint", e.policy ? json(s.checkpoint) : json(nullptr)},
        {"conditioning", e.policy ? json(e.policy->conditioning()) : json(nullptr)},
        {"goal_task", has_goal_task ? json(e.policy->goal_task()) : json(nullptr)}};
    const std::string started_event = json_text(started_json);
    if (options.video == "hq") {
      e.review = std::make_unique<ReviewVideoCapture>(ReviewVideoOptions{}, renderer_for_observations(),
                                                      *world);
      e.review->capture(*world);
    }
    episode = std::move(e);
    teleop_active = false;
    observe(episode->record, episode->progress);
    started.fetch_add(1);
    events(0, started_event);
  }

  void end_episode(const std::string& reason) {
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
    const bool saved = reason != "discarded";
    events(0, json_text(json{{"type", "episode_ended"},
                             {"reason", reason},
                             {"saved", saved},
                             {"id", saved ? json(s.id) : json(nullptr)},
                             {"driver", s.driver},
                             {"task", s.task},
                             {"success", s.progress.success},
                             {"partial", s.progress.partial},
                             {"steps", s.steps},
                             {"error", s.error ? json(*s.error) : json(nullptr)},
                             {"policy", e.policy ? e.policy->summary() : json(nullptr)}}));
    if (saved) recorder.submit(std::move(e.record), e.review ? e.review->take() : EpisodeVideo{});
    live_progress_stale = true;
  }

  void start_autorun_episode() {
    std::vector<std::size_t> single_step;
    for (std::size_t i = 0; i < tasks.size(); ++i) {
      if (!tasks[i].compositional) single_step.push_back(i);
    }
    task_index = single_step[autorun_task++ % single_step.size()];
    ++seed;
    world->reset(seed, task().start);
    reset_live_monitor();
    start_episode("expert", "", std::nullopt);
  }

  // --- commands ---------------------------------------------------------------------------

  void handle(SessionCommand& command) {
    const json& m = command.message;
    const std::string type = m.value("type", "");
    try {
      if (type == "reset") {
        reset(m);
      } else if (type == "teleop") {
        teleop(m);
      } else if (type == "start") {
        start(m);
      } else if (type == "stop") {
        if (!episode) throw sim::InputError("no episode is running");
        end_episode("stopped");
      } else if (type == "save_demo" || type == "discard_demo" || type == "rerecord_demo") {
        demo_command(type);
      } else {
        throw sim::InputError("unknown command '" + type + "'");
      }
    } catch (const std::exception& e) {
      events(command.viewer, error_event(e.what(), type));
    }
  }

  void reset(const json& m) {
    const std::string scene = string_or(m, "scene", world->scene().name);
    const std::string task_id = string_or(m, "task", scene == world->scene().name ? task().id : "");
    const std::uint64_t next_seed = whole_number_or(m, "seed", seed + 1);
    // validate everything before anything changes
    std::optional<std::size_t> next_task;
    if (scene == world->scene().name && !task_id.empty()) next_task = find_task_index(task_id);
    // a client names one of the station's scenes, never a manifest path of its choosing
    if (scene != world->scene().name) require_listed_scene(scene);
    if (episode) end_episode(episode->driver_kind == "teleop" ? "discarded" : "stopped");
    if (scene != world->scene().name) {
      load_scene(scene);
      if (!task_id.empty()) next_task = find_task_index(task_id);
    }
    if (next_task) task_index = *next_task;
    seed = next_seed;
    teleop_active = false;
    world->reset(seed, task().start);
    reset_live_monitor();
    publish_snapshot();
    send_status();
  }

  static void require_listed_scene(const std::string& name) {
    const std::vector<std::string> names = sim::list_scenes();
    if (std::find(names.begin(), names.end(), name) != names.end()) return;
    std::string known;
    for (const std::string& n : names) known += (known.empty() ? "" : ", ") + n;
    throw sim::InputError("no scene " + quoted_text(name) + " (scenes: " + known + ")");
  }

  std::size_t find_task_index(const std::string& id) const {
    for (std::size_t i = 0; i < tasks.size(); ++i) {
      if (tasks[i].id == id) return i;
    }
    std::string known;
    for (const sim::Task& t : tasks) known += (known.empty() ? "" : ", ") + t.id;
    throw sim::InputError("scene '" + world->scene().name + "' has no task '" + id +
                          "' (tasks: " + known + ")");
  }

  void teleop(const json& m) {
    if (episode && episode->driven()) {
      throw sim::InputError("the " + episode->driver_kind +
                            " is driving; stop its episode before teleoperating");
    }
    const sim::ActionLimits& limits = world->options().action_limits;
    const TeleopCommand command =
        parse_teleop(m, limits.max_translation_m, limits.max_rotation_rad, teleop_seq + 1);
    const sim::Action& a = command.action;
    teleop_seq = command.seq;
    const bool still = std::all_of(a.begin(), a.begin() + 6, [](double v) { return v == 0.0; });
    teleop_action = a;
    // a zero delta with the gripper where it is means "stop now", not "hold for a while"
    teleop_active = !(still && a[6] == gripper_command);
    teleop_time = Clock::now();
    if (!teleop_active) applied_seq = teleop_seq;
  }

  void start(const json& m) {
    const std::string driver = string_or(m, "driver", "");
    if (driver.empty()) throw sim::InputError("'driver' is required (teleop, expert or policy)");
    const std::string instruction = string_or(m, "instruction", "");
    if (instruction.size() > 1000) throw sim::InputError("'instruction' is longer than 1000 bytes");
    if (driver == "policy") return start_policy_episode(m, instruction);
    std::optional<sim::Image> goal;
    if (const auto g = m.find("goal"); g != m.end() && !g->is_null()) goal = goal_image(*g);
    start_episode(driver, instruction, std::move(goal));
  }

  sim::Image goal_image(const json& goal) {
    if (!goal.is_object()) throw sim::InputError("'goal' must be an object with 'source'");
    const std::string source = string_or(goal, "source", "");
    const std::string id = string_or(goal, "id", "");
    if (source == "current") return render_observation("over_shoulder");
    if (source == "task") {
      const std::string task_id = id.rfind("task:", 0) == 0 ? id.substr(5) : id;
      find_task_index(task_id);
      return goals.goal_image(world->scene().name, task_id, options.record_width,
                              options.record_height);
    }
    if (source == "episode") {
      const std::string episode_id = id.rfind("episode:", 0) == 0 ? id.substr(8) : id;
      const auto row = index.find(episode_id);
      if (!row) throw sim::InputError("goal: no recorded episode '" + episode_id + "'");
      return sim::read_episode_frame(row->file, "over_shoulder", row->summary.steps);
    }
    throw sim::InputError("goal 'source' must be task, episode or current, not '" + source + "'");
  }

  // --- policy episodes --------------------------------------------------------------------

  DrivingPolicy& find_policy(const std::string& id) {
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
  std::optional<std::size_t> task_of_instruction(const std::string& text) const {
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
  sim::EpisodeResult reach_goal(const sim::Task& goal_task, std::uint64_t from_seed) {
    if (!scratch || scratch->scene().name != world->scene().name) {
      scratch_renderer.reset();  // it draws the old world's model
      scratch.reset();
      scratch.emplace(sim::load_scene(world->scene().name));
    }
    return sim::run_expert_episode(*scratch, goal_task, from_seed, /*record=*/false);
  }

  sim::Image render_scratch() {
    if (!scratch_renderer) {
      scratch_renderer = std::make_unique<sim::Renderer>(scratch->model(), options.renderer);
    }
    return scratch_renderer->render(scratch->data(), "over_shoulder", options.record_width,
                                    options.record_height);
  }

  void start_policy_episode(const json& m, const std::string& typed_instruction) {
    // validate everything before the (slower) goal states are computed
    if (episode) throw sim::InputError("an episode is already running; stop it first");
    DrivingPolicy& chosen = find_policy(
        string_or(m, "policy", policies.size() == 1 ? policies.front()->description().id : ""));
    const DrivingPolicy::Description& info = chosen.description();
    if (!info.scene.empty() && info.scene != world->scene().name) {
      throw sim::InputError("policy '" + info.id + "' was trained on scene '" + info.scene +
                            "', and the station is on scene '" + world->scene().name +
                            "': reset to scene '" + info.scene + "' first");
    }
    const std::string& method_name = info.method;
    const std::string conditioning = string_or(m, "conditioning", info.language ? "language" : "goal");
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
    std::size_t episode_task = task_index;
    std::string instruction;
    if (conditioning == "language") {
      if (!goal_task_id.empty()) {
        throw sim::InputError("'goal_task' goes with conditioning 'goal', not 'language'");
      }
      instruction = typed_instruction.empty() ? task().instruction : typed_instruction;
      if (const auto matched = task_of_instruction(instruction)) episode_task = *matched;
    } else {
      if (goal_task_id.empty()) goal_task_id = task().id;
      episode_task = find_task_index(goal_task_id);
      // the instruction labels the episode; the policy never reads it
      instruction = typed_instruction.empty() ? tasks[episode_task].instruction : typed_instruction;
    }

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

    if (episode_task != task_index) {
      // the episode is of the instructed or goal task, and the checklist follows it; a world
      // untouched since its reset starts over from that task's start (the goal's start too)
      task_index = episode_task;
      if (world->step_index() == 0) {
        world->reset(seed, task().start);
        publish_snapshot();
      }
      reset_live_monitor();
    }
    auto driver = std::make_unique<PolicyDriver>(
        chosen, conditioning, conditioning == "goal" ? goal_task_id : "", std::move(gallery));
    driver->prepare = std::move(condition);
    start_episode("policy", instruction, std::move(goal_image), std::move(driver));
  }

  void demo_command(const std::string& type) {
    if (!episode || episode->driver_kind != "teleop") {
      throw sim::InputError("no teleop demo is being recorded");
    }
    if (type == "save_demo") return end_episode("stopped");
    const std::uint64_t demo_seed = episode->seed;
    const std::string instruction = episode->record.summary.instruction;
    std::optional<sim::Image> goal = episode->record.goal_image;
    end_episode("discarded");
    if (type == "rerecord_demo") {
      seed = demo_seed;
      world->reset(seed, task().start);
      reset_live_monitor();
      start_episode("teleop", instruction, std::move(goal));
    }
  }
};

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
