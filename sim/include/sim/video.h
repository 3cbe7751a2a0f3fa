#pragma once

#include <filesystem>
#include <memory>
#include <string>
#include <vector>

#include "sim/image.h"

namespace tra::sim {

/// Writes RGB frames to a browser-playable video: H.264 in MP4 where the platform's encoder
/// has it, else VP8 in WebM. The extension of the path is replaced by the container's.
/// Movable, not copyable; closes the file on destruction.
class VideoWriter final {
 public:
  /// Opens `path` for frames of width x height at `fps`; throws RenderError naming the path.
  VideoWriter(std::filesystem::path path, double fps, int width, int height);
  VideoWriter(VideoWriter&&) noexcept;
  VideoWriter& operator=(VideoWriter&&) noexcept;
  ~VideoWriter();

  /// Appends a frame; throws RenderError if its size differs from the video's.
  void write(const Image& frame);
  /// Finishes the file. Further writes throw.
  void close();
  /// The file actually written (with the container's extension).
  const std::filesystem::path& path() const;
  /// "h264" or "vp8".
  const std::string& codec() const;
  int frames() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

/// Lays frames out in a grid of `columns`, each with an optional caption drawn in its corner.
/// Frames must share one size; throws RenderError otherwise.
Image contact_sheet(const std::vector<Image>& frames, int columns,
                    const std::vector<std::string>& captions = {});

/// A contact sheet of an episode: `tiles` of its frames spread evenly over it, the first and the
/// last included, with their captions, in rows of `columns`.
Image episode_sheet(const std::vector<Image>& frames, const std::vector<std::string>& captions,
                    int tiles = 12, int columns = 4);

}  // namespace tra::sim
