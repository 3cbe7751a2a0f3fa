#pragma once

// Private to station/live; what the session's files share: Session::Impl, the state the
// simulation thread owns, and the helpers of more than one of session*.cc and policy_episode.cc.

#include <atomic>
#include <chrono>
#include <condition_variable>
#include <cstddef>
#include <cstdint>
#include <deque>
#include <functional>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <thread>
#include <vector>

#include <nlohmann/json.hpp>

#include "live/policy_episode.h"
#include "live/policy_thread.h"
#include "live/session.h"
#include "sim/episodes/episode.h"
#include "sim/physics/world.h"
#include "sim/tasks/task.h"
#include "store/review_video.h"

namespace tra::station {

namespace session_detail {

// an `error` event (docs/api.md) with `message`, naming the command that failed (none: "")
std::string error_event(const std::string& message, const std::string& command);

}  // namespace session_detail

struct Session::Impl {
  using Clock = std::chrono::steady_clock;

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
  std::string scene_name;               // guarded by mutex for scene()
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
    std::unique_ptr<PolicyDriver> policy;        // when a policy drives (then `driver` is null)
    std::uint64_t policy_ticket = 0;             // the number of the step it waits for
    Clock::time_point last_step_at;              // its start, then its last control step (watchdog)
    bool scored = true;                          // false: no automatic score (StartChoice)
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
       SessionLinks links, PolicyList loaded);

  // --- the scene (session.cc) -------------------------------------------------------------

  const sim::Task& task() const;
  void load_scene(const std::string& name);
  void reset_live_monitor();

  // --- the loop (session.cc) --------------------------------------------------------------

  void run();
  void fail_episode(const std::string& message, const std::string& reason = "error");
  double stall_limit_s(const Episode& e) const;
  void check_watchdog();
  bool teleop_fresh() const;
  bool wants_to_step() const;
  void advance();
  struct SlowPhysics;
  void control_step(const sim::Action& action);
  void observe(sim::EpisodeRecord& r, const sim::TaskProgress& progress);
  sim::Renderer& renderer_for_observations();
  sim::Image render_observation(const char* camera);
  void publish_snapshot();
  void send_status();

  // --- episodes (session_episodes.cc) -----------------------------------------------------

  std::string why_not_saved() const;
  // What a start command settles about its episode before it begins (session_commands.cc):
  // the task it is of, whether it is scored, and whether it begins where the world is left
  // rather than from a reset of its task's start at `seed`.
  struct StartChoice {
    std::size_t task = 0;
    bool scored = true;
    bool from_here = false;
    std::uint64_t seed = 0;
  };
  void start_episode(const std::string& driver_kind, const std::string& instruction,
                     std::optional<sim::Image> goal, const StartChoice& choice,
                     std::unique_ptr<PolicyDriver> policy = nullptr);
  void end_episode(const std::string& reason);
  void start_autorun_episode();
  void demo_command(const std::string& type);

  // --- commands (session_commands.cc) -----------------------------------------------------

  void handle(SessionCommand& command);
  void reset(const nlohmann::json& m);
  static void require_listed_scene(const std::string& name);
  std::size_t find_task_index(const std::string& id) const;
  void teleop(const nlohmann::json& m);
  void start(const nlohmann::json& m, int viewer);
  std::optional<StartChoice> choose_start(const nlohmann::json& m, const std::string& instruction,
                                          std::optional<std::size_t> goal_task, int viewer);
  nlohmann::json task_candidates(const std::string& instruction);
  void begin(const StartChoice& choice);
  sim::Image goal_image(const nlohmann::json& goal);

  // --- policy episodes (policy_episode.cc) ------------------------------------------------

  struct FinishedStepNotice;
  void advance_policy_episode();
  DrivingPolicy& find_policy(const std::string& id);
  std::optional<std::size_t> task_of_instruction(const std::string& text) const;
  sim::EpisodeResult reach_goal(const sim::Task& goal_task, std::uint64_t from_seed);
  sim::Image render_scratch();
  void start_policy_episode(const nlohmann::json& m, const std::string& typed_instruction,
                            int viewer);
};

}  // namespace tra::station
