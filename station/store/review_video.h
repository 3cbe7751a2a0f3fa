#pragma once

#include <filesystem>
#include <optional>
#include <string>
#include <vector>

#include "sim/episodes/episode_file.h"
#include "sim/physics/world.h"
#include "sim/render/image.h"
#include "sim/render/renderer.h"

namespace tra::station {

/// The video a person scores an episode from: one camera, larger and smoother than the frames
/// the policy sees, rendered from the physics substeps between control steps.
struct ReviewVideoOptions {
  std::string camera = "over_shoulder";
  int width = 320, height = 240;
  /// Frames per second at least; the video runs at the smallest multiple of the control rate
  /// that reaches it (15 fps at 5 Hz control: three frames per step).
  double min_fps = 15.0;
};

/// A finished episode's video frames and their rate.
struct EpisodeVideo {
  std::vector<sim::Image> frames;
  double fps = 0.0;
};

/// Renders a review video while an episode runs: capture() a frame of the start, then call
/// after_substep() after every physics substep (World::step's after_substep); it renders
/// frames_per_step() frames spread evenly over each control step, the last at its end. So an
/// episode of T steps gives 1 + T * frames_per_step() frames. Keeps `renderer` (which must draw
/// the world's model and outlive this); not copyable.
class ReviewVideoCapture final {
 public:
  /// Throws std::invalid_argument when the size is outside 16..640 x 16..480 (the offscreen
  /// buffer of the scenes) or min_fps is not in (0, the physics rate].
  ReviewVideoCapture(ReviewVideoOptions options, sim::Renderer& renderer, const sim::World& world);
  ReviewVideoCapture(const ReviewVideoCapture&) = delete;
  ReviewVideoCapture& operator=(const ReviewVideoCapture&) = delete;

  int frames_per_step() const { return frames_per_step_; }
  double fps() const { return fps_; }
  /// Renders a frame of the world as it is now.
  void capture(const sim::World& world);
  /// Renders a frame when `substep` (1 .. substeps per control step) ends one of the step's
  /// frames_per_step() equal slices.
  void after_substep(const sim::World& world, int substep);
  /// The frames so far, leaving none.
  EpisodeVideo take();

 private:
  ReviewVideoOptions options_;
  sim::Renderer& renderer_;
  int substeps_ = 1;
  int frames_per_step_ = 1;
  double fps_ = 0.0;
  std::vector<sim::Image> frames_;
};

/// Writes an episode's browser-playable video to `final_path` (its extension replaced by the
/// container's, sim::VideoWriter): `video`'s frames at its rate when it has any, else the
/// record's over_shoulder frames at the control rate; nothing when neither has frames. Written
/// under a hidden name (`.<id>.video.tmp`) and renamed, so a crash never leaves half a video in
/// view; returns the file written (nullopt: no frames). Throws what sim::VideoWriter or the file
/// system throws (an incomplete video included), and leaves no file behind then.
std::optional<std::filesystem::path> write_episode_video(const sim::EpisodeRecord& record,
                                                         const EpisodeVideo& video,
                                                         const std::filesystem::path& final_path);

}  // namespace tra::station
