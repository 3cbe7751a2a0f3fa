#pragma once

#include <filesystem>
#include <memory>
#include <string>
#include <vector>

#include "sim/render/image.h"

namespace tra::sim {

/// The browser-playable codec this platform's OpenCV can write: "h264" (MP4) or "vp8" (WebM),
/// the first that writes and reads back a short test video in the system's temporary folder;
/// probed once per process. Empty when neither works.
const std::string& working_video_codec();

/// Writes RGB frames to a browser-playable video in working_video_codec(). The extension of the
/// path is replaced by the container's. Movable, not copyable; closes the file on destruction.
class VideoWriter final {
 public:
  /// Opens `path` for frames of width x height at `fps`; throws RenderError naming the path
  /// (also when no codec works here).
  VideoWriter(std::filesystem::path path, double fps, int width, int height);
  VideoWriter(VideoWriter&&) noexcept;
  VideoWriter& operator=(VideoWriter&&) noexcept;
  ~VideoWriter();

  /// Appends a frame; throws RenderError if its size differs from the video's.
  void write(const Image& frame);
  /// Finishes the file and checks it: it must read back with every frame written (a full disk
  /// leaves it short or empty); throws RenderError naming it otherwise. Further writes throw.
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
