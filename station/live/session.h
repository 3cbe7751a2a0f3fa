#pragma once

#include <cstdint>
#include <functional>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "live/live_view.h"
#include "policies/driving_policy.h"
#include "sim/render/image.h"
#include "sim/render/renderer.h"
#include "store/recorder.h"

namespace tra::station {

class GoalGallery;

struct SessionOptions {
  std::string scene = "drawer";
  /// Simulated seconds per wall-clock second; 0 runs as fast as the machine allows.
  double speed = 1.0;
  /// Size of the frames recorded with each episode (the policy's resolution), pixels.
  int record_width = 128, record_height = 128;
  /// The video recorded with each episode: "hq", the one a person scores from (review_video.h:
  /// over_shoulder at 320 x 240 and 15 fps, rendered from the physics substeps), or "policy",
  /// the recorded over_shoulder frames at the control rate.
  std::string video = "hq";
  /// "" (the operator drives) or "expert": run and record scripted-expert episodes over the
  /// scene's single-step tasks, one after another, for soak tests and benchmarks.
  std::string autorun;
  std::uint64_t first_seed = 0;
  sim::RendererOptions renderer;
  /// The engine the scene is simulated with; a scene it cannot simulate is refused when loaded.
  sim::Physics physics = sim::Physics::kMuJoCo;
  /// When a running episode counts as stalled and ends with reason `stalled`, recorded: no
  /// control step for the driver's limit (an idle teleop demo, a policy that never answers),
  /// or one control step whose physics takes longer than `physics_step_s` beyond pacing.
  /// Seconds; 0 turns a limit off.
  struct Watchdog {
    double teleop_s = 300, expert_s = 30, policy_s = 120, physics_step_s = 10;
  } watchdog;
};

/// A command from a viewer: the parsed JSON message of docs/api.md's "client to server" section.
struct SessionCommand {
  int viewer = 0;
  nlohmann::json message;
};

/// Where the session's events go: `viewer` 0 means every viewer.
using EventSink = std::function<void(int viewer, const std::string& json)>;

/// What the session needs from the network side: where events go and how many watch.
struct SessionLinks {
  EventSink events;
  std::function<int()> viewer_count;
  /// Why an episode started now could not be saved (the recordings folder is full, say), or
  /// empty when it could; none given: always saved. No episode starts while it says why.
  std::function<std::string()> recording_problem;
};

/// Trained policies a session may start episodes with, each named by its checkpoint id.
using PolicyList = std::vector<std::unique_ptr<DrivingPolicy>>;

/// The simulation thread of `station serve`: owns the world, takes commands from a queue
/// (teleop, reset, start and stop episodes), steps in real time (or faster, see speed), publishes
/// snapshots to the live view about every 20 ms of simulated time, reports status at 5 Hz, and
/// hands every finished episode to the recorder. Errors in a command become an `error` event to
/// the viewer that sent it; a diverging simulation, an action the world refuses and an episode
/// the watchdog finds stalled end the episode, recorded with the error.
/// A policy episode runs one of `policies` on a policy thread of its own (PolicyThread), one
/// inference per control step on a copy of the state the step starts from, while this thread
/// keeps serving commands and the live view; a policy that throws ends its episode with the
/// error recorded, and the session carries on. A policy's conditioning runs there too, and an
/// episode that ends while its policy is in a call interrupts it (DrivingPolicy::interrupt), so
/// no remote server can hold the simulation thread.
/// Not copyable; the destructor stops the thread (a running episode is recorded as stopped).
class Session final {
 public:
  /// Loads the scene (throws sim::InputError naming it, or a video other than hq or policy)
  /// and starts the thread, which from then
  /// on owns `policies` (ids must be unique).
  Session(SessionOptions options, LiveView& live_view, Recorder& recorder, GoalGallery& goals,
          EpisodeIndex& index, SessionLinks links, PolicyList policies = {});
  ~Session();
  Session(const Session&) = delete;
  Session& operator=(const Session&) = delete;

  /// Queues a command and returns at once; commands run in the order submitted. A teleop
  /// command replaces a teleop command of the same viewer still waiting. False, and nothing
  /// queued, when 256 commands wait already (the simulation thread is behind).
  [[nodiscard]] bool submit(SessionCommand command);
  /// The scene now loaded.
  std::string scene() const;
  /// Episodes started since the session began.
  int episodes_started() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace tra::station
