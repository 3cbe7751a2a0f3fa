#pragma once

#include <array>
#include <cstdint>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include <mujoco/mujoco.h>

#include "sim/render/renderer.h"

namespace tra::station {

/// What the live view needs to draw one moment of the simulation: the model (a copy owned for
/// rendering, shared by all snapshots of one scene) and the positions, plus what the frame header
/// reports about that moment.
struct StateSnapshot {
  std::shared_ptr<const mjModel> model;
  std::vector<double> qpos;
  std::vector<double> mocap_pos, mocap_quat;
  double time_s = 0.0;
  int step = 0;
  std::array<double, 3> ee_m{};
  double gripper = 1.0;
  /// Sequence number of the last teleop command applied (0 for none).
  std::int64_t cmd_seq = 0;
  /// Wall clock (ms since the epoch) when the state was captured.
  std::int64_t captured_ms = 0;
};

/// The cameras streamed live, in the order of their slots.
inline constexpr std::array<const char*, 2> kLiveCameras = {"over_shoulder", "wrist"};

/// The largest main-camera frame the live view streams, pixels (1080p): larger frames would
/// take a software renderer seconds each and a browser's bandwidth for nothing.
inline constexpr int kMaxStreamWidth = 1920, kMaxStreamHeight = 1080;

struct LiveViewOptions {
  /// Size of the main camera's frames, pixels, 1..kMaxStreamWidth x 1..kMaxStreamHeight; the
  /// wrist camera streams at half of it. The renderer's offscreen buffer is made to fit it
  /// (sim::RendererOptions::fit_image), whatever the scene's `offwidth`/`offheight`.
  int width = 640, height = 480;
  /// Frames per second at most (the main camera); the wrist camera gets every other frame.
  double max_fps = 40.0;
  int jpeg_quality = 80;
  sim::RendererOptions renderer;
};

/// The render thread: owns an EGL context, renders the newest published snapshot of both live
/// cameras, encodes JPEG and hands each frame message (the binary layout of docs/api.md) to
/// `on_frame` with its camera slot. Snapshots published faster than it renders are skipped (the
/// newest wins); nothing is rendered while `has_viewers` says nobody watches.
/// Not copyable; the destructor stops and joins the thread.
class LiveView final {
 public:
  using FrameCallback = std::function<void(std::size_t slot, std::shared_ptr<const std::string>)>;
  /// Throws std::invalid_argument naming the size when `options.width` x `options.height` is
  /// outside 1..kMaxStreamWidth x 1..kMaxStreamHeight.
  LiveView(LiveViewOptions options, FrameCallback on_frame, std::function<bool()> has_viewers);
  ~LiveView();
  LiveView(const LiveView&) = delete;
  LiveView& operator=(const LiveView&) = delete;

  /// Replaces the pending snapshot (never blocks on rendering), after handing it to the
  /// observer if there is one.
  void publish(StateSnapshot snapshot);
  /// Someone else who wants every published snapshot (the DDS bridge), called on the publishing
  /// thread; it must return at once. Set it before the first publish().
  void set_snapshot_observer(std::function<void(const StateSnapshot&)> observer);
  /// Main-camera frames rendered per second over the last second or so.
  double fps() const;
  /// The EGL context's description once the first snapshot arrived (empty before, and if the
  /// context could not be made).
  std::string egl_description() const;
  const LiveViewOptions& options() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

/// Puts a snapshot's positions into `data` (of the snapshot's model) and computes the
/// kinematics, centres of mass and cameras: what drawing and reading site poses need.
void load_snapshot(const StateSnapshot& snapshot, mjData* data);

/// Builds a frame message: 4-byte little-endian header length, the JSON header, the JPEG bytes.
std::string frame_message(const std::string& header_json, const std::string& jpeg);

}  // namespace tra::station
