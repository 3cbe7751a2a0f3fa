#pragma once

#include <chrono>
#include <functional>
#include <memory>
#include <string>

#include "dds/entities.h"
#include "live/live_view.h"
#include "sim/render/renderer.h"

namespace tra::station::dds {

struct BridgeOptions {
  DomainOptions domain;
  /// Joint states and the end-effector pose are published this often, from the newest state.
  double state_hz = 30.0;
  /// Both cameras are published this often, at the policy's resolution (rendered again only
  /// when the world has moved).
  double image_hz = 10.0;
  int image_width = 128, image_height = 128;
  sim::RendererOptions renderer;
  /// The station's control rate and teleop limits: a Twist (m/s, rad/s) becomes a per-step delta
  /// of velocity / control_hz, clamped to the limits.
  double control_hz = 5.0;
  double max_translation_m = 0.05, max_rotation_rad = 0.25;
  /// Without a command for this long (or once no command publisher is matched) the bridge gives
  /// the control lock back, so a browser can take it.
  std::chrono::milliseconds command_hold{1000};
};

/// How the bridge reaches the station: `command` hands a WebSocket command (docs/api.md's client
/// messages, as JSON text) to the server as the bridge's own viewer, so that the control lock and
/// every check of a browser's commands apply to DDS peers too.
struct BridgeLinks {
  std::function<void(std::string json)> command;
};

/// Counts of what the bridge did, for logs and tests.
struct BridgeCounters {
  long long joint_states = 0, images = 0, events = 0, commands = 0, refused = 0;
  /// Readers matched now (refreshed every 100 ms): of the joint states, of either camera, of
  /// the episode events.
  int joint_state_readers = 0, image_readers = 0, event_readers = 0;
};

/// The station on DDS, with ROS 2 names and types (station/dds/messages.h): publishes joint
/// states, the end-effector pose, both cameras as sensor_msgs/Image and episode events; reads
/// rt/cmd_vel (geometry_msgs/Twist) and rt/gripper_command (std_msgs/Float64, 0 closed .. 1 open)
/// and drives the arm with them under the control lock. Runs a thread of its own, with its own EGL
/// context for the images; a peer that appears, vanishes or sends nonsense never stops it.
/// Not copyable; the destructor stops the thread.
class Bridge final {
 public:
  /// Joins the domain and creates every topic; throws DdsError when it cannot.
  Bridge(BridgeOptions options, BridgeLinks links);
  ~Bridge();
  Bridge(const Bridge&) = delete;
  Bridge& operator=(const Bridge&) = delete;

  /// A new state of the world (any thread; never blocks on DDS): the newest one wins.
  void observe(const StateSnapshot& snapshot);
  /// A message the server sends the bridge's viewer (events, control changes, errors about its
  /// commands); any thread.
  void receive(std::shared_ptr<const std::string> text);
  BridgeCounters counters() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace tra::station::dds
