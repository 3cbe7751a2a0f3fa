#include "store/review_video.h"

#include <cmath>
#include <stdexcept>

#include "sim/render/video.h"

namespace tra::station {

namespace fs = std::filesystem;

ReviewVideoCapture::ReviewVideoCapture(ReviewVideoOptions options, sim::Renderer& renderer,
                                       const sim::World& world)
    : options_(std::move(options)), renderer_(renderer), substeps_(world.substeps_per_control()) {
  if (options_.width < 16 || options_.width > 640 || options_.height < 16 || options_.height > 480) {
    throw std::invalid_argument("review video: " + std::to_string(options_.width) + "x" +
                                std::to_string(options_.height) +
                                " is outside 16x16 to 640x480 pixels");
  }
  const double control_hz = world.options().control_hz;
  const double physics_hz = control_hz * substeps_;
  if (!(options_.min_fps > 0.0) || options_.min_fps > physics_hz) {
    throw std::invalid_argument("review video: " + std::to_string(options_.min_fps) +
                                " fps is not in (0, " + std::to_string(physics_hz) +
                                "], the physics rate");
  }
  // a hair of slack, so that 15 fps at 5 Hz is 3 frames a step, not 4
  frames_per_step_ = static_cast<int>(std::ceil(options_.min_fps / control_hz - 1e-9));
  fps_ = frames_per_step_ * control_hz;
}

void ReviewVideoCapture::capture(const sim::World& world) {
  frames_.push_back(renderer_.render(world.data(), options_.camera, options_.width, options_.height));
}

void ReviewVideoCapture::after_substep(const sim::World& world, int substep) {
  // frame i of the step falls on the substep where i * substeps / frames_per_step is reached
  const long long before = static_cast<long long>(substep - 1) * frames_per_step_ / substeps_;
  const long long now = static_cast<long long>(substep) * frames_per_step_ / substeps_;
  if (now > before) capture(world);
}

EpisodeVideo ReviewVideoCapture::take() {
  EpisodeVideo video{std::move(frames_), fps_};
  frames_.clear();
  return video;
}

std::optional<fs::path> write_episode_video(const sim::EpisodeRecord& record,
                                            const EpisodeVideo& video, const fs::path& final_path) {
  const std::vector<sim::Image>* frames = &video.frames;
  double fps = video.fps;
  if (frames->empty()) {
    const auto recorded = record.frames.find("over_shoulder");
    if (recorded == record.frames.end() || recorded->second.empty()) return std::nullopt;
    frames = &recorded->second;
    fps = record.summary.control_hz;
  }
  const fs::path partial = final_path.parent_path() / ("." + record.summary.id + ".video.tmp");
  std::optional<fs::path> written;  // the partial file, once the writer has named it
  try {
    const sim::Image& first = frames->front();
    sim::VideoWriter writer(partial, fps, first.width, first.height);
    written = writer.path();
    for (const sim::Image& frame : *frames) writer.write(frame);
    writer.close();
    const fs::path target = fs::path(final_path).replace_extension(writer.path().extension());
    fs::rename(writer.path(), target);
    return target;
  } catch (...) {
    std::error_code ignored;
    if (written) fs::remove(*written, ignored);
    throw;
  }
}

}  // namespace tra::station
