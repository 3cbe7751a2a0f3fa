#include "session.h"

#include <algorithm>
#include <atomic>
#include <chrono>
#include <condition_variable>
#include <cstdio>
#include <deque>
#include <mutex>
#include <thread>

#include "clock.h"
#include "goal_gallery.h"
#include "sim/error.h"
#include "sim/expert.h"
#include "sim/object_state.h"
#include "sim/progress_json.h"
#include "sim/scene.h"
#include "sim/task.h"
#include "sim/world.h"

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

std::string error_event(const std::string& message, const std::string& command) {
  return json{{"type", "error"},
              {"message", message},
              {"command", command.empty() ? json(nullptr) : json(command)}}
      .dump();
}

std::vector<std::uint8_t> sub_goal_flags(const sim::TaskProgress& progress) {
  std::vector<std::uint8_t> flags;
  for (const sim::SubGoal& g : progress.sub_goals) flags.push_back(g.met ? 1 : 0);
  return flags;
}

double number_or(const json& message, const char* key, double fallback) {
  const auto it = message.find(key);
  if (it == message.end() || it->is_null()) return fallback;
  if (!it->is_number()) throw sim::InputError(std::string("'") + key + "' must be a number");
  return it->get<double>();
}

std::string string_or(const json& message, const char* key, const std::string& fallback) {
  const auto it = message.find(key);
  if (it == message.end() || it->is_null()) return fallback;
  if (!it->is_string()) throw sim::InputError(std::string("'") + key + "' must be a string");
  return it->get<std::string>();
}

struct ModelDeleter {
  void operator()(const mjModel* m) const { mj_deleteModel(const_cast<mjModel*>(m)); }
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

  // the command queue, shared with the network thread
  mutable std::mutex mutex;
  std::condition_variable wake;
  std::deque<SessionCommand> commands;
  bool stopping = false;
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
  };
  std::optional<Episode> episode;
  std::size_t autorun_task = 0;

  Clock::time_point last_status{}, last_snapshot{};
  std::thread thread;

  Impl(SessionOptions o, LiveView& lv, Recorder& r, GoalGallery& g, EpisodeIndex& i,
       SessionLinks links)
      : options(std::move(o)),
        live_view(lv),
        recorder(r),
        goals(g),
        index(i),
        events(std::move(links.events)),
        viewer_count(std::move(links.viewer_count)) {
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
    sim::World next(std::move(scene));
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
      for (SessionCommand& command : batch) handle(command);
      try {
        advance();
      } catch (const std::exception& e) {
        // nothing the operator sends may stop the loop; say what happened and carry on
        events(0, error_event(e.what(), ""));
        std::this_thread::sleep_for(std::chrono::milliseconds(200));
      }
      const auto now = Clock::now();
      if (now - last_snapshot > kIdleSnapshotPeriod) publish_snapshot();
      if (now - last_status > kStatusPeriod) send_status();
    }
    if (episode) end_episode("stopped");
  }

  bool teleop_fresh() const {
    return teleop_active && Clock::now() - teleop_time < kTeleopFresh;
  }

  bool wants_to_step() const {
    return (episode && episode->driver) || teleop_fresh() || (!options.autorun.empty());
  }

  void advance() {
    if (!episode && options.autorun == "expert") start_autorun_episode();
    if (episode && episode->driver) {
      const sim::Action action = episode->driver->act(*world);
      if (episode->driver->finished()) return end_episode("finished");
      control_step(action);
    } else if (teleop_fresh()) {
      applied_seq = teleop_seq;
      control_step(teleop_action);
    }
  }

  void control_step(const sim::Action& action) {
    const auto step_start = Clock::now();
    const double dt = world->model()->opt.timestep;
    try {
      world->step(action, [&](int substep) {
        if (substep % kSubstepsPerSnapshot != 0) return;
        if (options.speed > 0) {
          std::this_thread::sleep_until(
              step_start + std::chrono::duration_cast<Clock::duration>(
                               std::chrono::duration<double>(substep * dt / options.speed)));
        }
        publish_snapshot();
      });
    } catch (const sim::SimulationError& e) {
      events(0, error_event(e.what(), ""));
      if (episode) {
        episode->record.summary.error = e.what();
        end_episode("error");
      }
      world->reset(seed, task().start);
      reset_live_monitor();
      return;
    }
    gripper_command = action[6];
    live_progress_stale = true;
    if (!episode) return;

    Episode& e = *episode;
    e.progress = e.monitor->update(*world);
    sim::EpisodeRecord& r = e.record;
    r.actions.push_back(action);
    r.step_wall_s.push_back(std::chrono::duration<double>(Clock::now() - step_start).count());
    observe(r, e.progress);
    const int steps = static_cast<int>(r.actions.size());
    if (e.driver && e.progress.success) return end_episode("success");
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

  sim::Image render_observation(const char* camera) {
    if (!observation_renderer) {
      observation_renderer = std::make_unique<sim::Renderer>(world->model(), options.renderer);
    }
    return observation_renderer->render(world->data(), camera, options.record_width,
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
    if (episode) {
      const sim::EpisodeSummary& s = episode->record.summary;
      status["episode"] = {{"driver", s.driver},
                           {"kind", s.kind},
                           {"instruction", s.instruction},
                           {"step", episode->record.actions.size()},
                           {"step_limit", episode->step_limit},
                           {"goal", episode->record.goal_image.has_value()}};
    }
    events(0, status.dump());
  }

  // --- episodes ---------------------------------------------------------------------------

  void start_episode(const std::string& driver_kind, const std::string& instruction,
                     std::optional<sim::Image> goal) {
    if (episode) throw sim::InputError("an episode is already running; stop it first");
    Episode e;
    e.driver_kind = driver_kind;
    if (driver_kind == "expert") {
      e.driver = std::make_unique<sim::ScriptedExpert>(task().expert);
    } else if (driver_kind == "policy") {
      throw sim::InputError(
          "no policy is loaded: start the station with --policy CHECKPOINT to run one");
    } else if (driver_kind != "teleop") {
      throw sim::InputError("unknown driver '" + driver_kind +
                            "' (expected teleop, expert or policy)");
    }
    e.monitor.emplace(task(), *world);
    e.progress = e.monitor->update(*world);
    e.seed = seed;
    e.step_limit = task().step_limit;
    e.started = Clock::now();
    sim::EpisodeSummary& s = e.record.summary;
    const auto started_at = std::chrono::system_clock::now();
    s.id = sim::make_episode_id(started_at, world->scene().name, task().id, seed);
    s.scene = world->scene().name;
    s.task = task().id;
    s.instruction = instruction.empty() ? task().instruction : instruction;
    s.driver = e.driver ? e.driver->name() : "teleop";
    s.kind = driver_kind == "teleop" ? "demo" : "eval";
    s.seed = seed;
    s.started_at = sim::format_utc_timestamp(started_at);
    s.cameras.assign(kLiveCameras.begin(), kLiveCameras.end());
    s.frame_width = options.record_width;
    s.frame_height = options.record_height;
    e.record.goal_image = std::move(goal);
    s.has_goal_image = e.record.goal_image.has_value();
    const std::string started_event = json{{"type", "episode_started"},
                                           {"driver", s.driver},
                                           {"kind", s.kind},
                                           {"task", s.task},
                                           {"instruction", s.instruction},
                                           {"seed", s.seed}}
                                          .dump();
    episode = std::move(e);
    teleop_active = false;
    observe(episode->record, episode->progress);
    started.fetch_add(1);
    events(0, started_event);
  }

  void end_episode(const std::string& reason) {
    Episode e = std::move(*episode);
    episode.reset();
    teleop_active = false;
    sim::EpisodeSummary& s = e.record.summary;
    s.steps = static_cast<int>(e.record.actions.size());
    s.progress = e.progress;
    s.wall_s = std::chrono::duration<double>(Clock::now() - e.started).count();
    const bool saved = reason != "discarded";
    events(0, json{{"type", "episode_ended"},
                   {"reason", reason},
                   {"saved", saved},
                   {"id", saved ? json(s.id) : json(nullptr)},
                   {"success", s.progress.success},
                   {"partial", s.progress.partial},
                   {"steps", s.steps},
                   {"error", s.error ? json(*s.error) : json(nullptr)}}
                  .dump());
    if (saved) recorder.submit(std::move(e.record));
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
    const double seed_value = number_or(m, "seed", static_cast<double>(seed + 1));
    if (seed_value < 0 || seed_value != std::floor(seed_value) || seed_value > 9.0e15) {
      throw sim::InputError("'seed' must be a whole number >= 0");
    }
    // validate everything before anything changes
    std::optional<std::size_t> next_task;
    if (scene == world->scene().name && !task_id.empty()) next_task = find_task_index(task_id);
    if (episode) end_episode(episode->driver_kind == "teleop" ? "discarded" : "stopped");
    if (scene != world->scene().name) {
      load_scene(scene);
      if (!task_id.empty()) next_task = find_task_index(task_id);
    }
    if (next_task) task_index = *next_task;
    seed = static_cast<std::uint64_t>(seed_value);
    teleop_active = false;
    world->reset(seed, task().start);
    reset_live_monitor();
    publish_snapshot();
    send_status();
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
    if (episode && episode->driver) {
      throw sim::InputError("the " + episode->driver_kind +
                            " is driving; stop its episode before teleoperating");
    }
    const auto action = m.find("action");
    if (action == m.end() || !action->is_array() || action->size() != 7) {
      throw sim::InputError("'action' must be an array of 7 numbers");
    }
    sim::Action a;
    for (std::size_t i = 0; i < 7; ++i) {
      if (!(*action)[i].is_number()) {
        throw sim::InputError("action[" + std::to_string(i) + "] must be a number");
      }
      a[i] = (*action)[i].get<double>();
    }
    const sim::ActionLimits& limits = world->options().action_limits;
    for (int i = 0; i < 3; ++i) a[i] = std::clamp(a[i], -limits.max_translation_m, limits.max_translation_m);
    for (int i = 3; i < 6; ++i) a[i] = std::clamp(a[i], -limits.max_rotation_rad, limits.max_rotation_rad);
    if (!(a[6] >= 0.0 && a[6] <= 1.0)) throw sim::InputError("action[6] (gripper) must be in [0, 1]");
    teleop_seq = static_cast<std::int64_t>(number_or(m, "seq", static_cast<double>(teleop_seq + 1)));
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
                 GoalGallery& goals, EpisodeIndex& index, SessionLinks links)
    : impl_(std::make_unique<Impl>(std::move(options), live_view, recorder, goals, index,
                                   std::move(links))) {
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

void Session::submit(SessionCommand command) {
  {
    std::lock_guard lock(impl_->mutex);
    impl_->commands.push_back(std::move(command));
  }
  impl_->wake.notify_one();
}

std::string Session::scene() const {
  std::lock_guard lock(impl_->mutex);
  return impl_->scene_name;
}

int Session::episodes_started() const { return impl_->started.load(); }

}  // namespace tra::station
