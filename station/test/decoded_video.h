#pragma once

// A video as a player sees it, decoded frame by frame, for tests of the recorded videos.

#include <filesystem>

#include <opencv2/core.hpp>
#include <opencv2/videoio.hpp>

namespace tra::station {

struct DecodedVideo {
  int frames = 0;
  int width = 0, height = 0;  ///< of the last frame
  bool same_size = true;      ///< every frame of that size
  double fps = 0;
};

/// Decodes `path` through FFmpeg; no frames when it does not open.
inline DecodedVideo decode_video(const std::filesystem::path& path) {
  cv::VideoCapture video(path.string(), cv::CAP_FFMPEG);
  DecodedVideo out;
  if (!video.isOpened()) return out;
  out.fps = video.get(cv::CAP_PROP_FPS);
  for (cv::Mat frame; video.read(frame);) {
    if (out.frames > 0 && (frame.cols != out.width || frame.rows != out.height)) out.same_size = false;
    ++out.frames;
    out.width = frame.cols;
    out.height = frame.rows;
  }
  return out;
}

}  // namespace tra::station
