#include "sim/render/video.h"

#include <unistd.h>

#include <algorithm>
#include <filesystem>

#include <opencv2/imgproc.hpp>
#include <opencv2/videoio.hpp>

#include "sim/base/error.h"

namespace tra::sim {
namespace {

cv::Mat as_bgr(const Image& image) {
  cv::Mat rgb(image.height, image.width, CV_8UC3, const_cast<std::uint8_t*>(image.rgb.data()));
  cv::Mat bgr;
  cv::cvtColor(rgb, bgr, cv::COLOR_RGB2BGR);
  return bgr;
}

}  // namespace

struct VideoWriter::Impl {
  cv::VideoWriter writer;
  std::filesystem::path path;
  std::string codec;
  int width = 0, height = 0, frames = 0;
};

namespace {

struct Codec {
  const char* name;
  const char* fourcc;
  const char* extension;
};
constexpr Codec kCodecs[] = {{"h264", "avc1", ".mp4"}, {"vp8", "VP80", ".webm"}};

int fourcc_of(const Codec& c) {
  return cv::VideoWriter::fourcc(c.fourcc[0], c.fourcc[1], c.fourcc[2], c.fourcc[3]);
}

int frames_in(const std::filesystem::path& path) {
  cv::VideoCapture capture(path.string(), cv::CAP_FFMPEG);
  if (!capture.isOpened()) return -1;
  int frames = 0;
  cv::Mat frame;
  while (capture.read(frame)) ++frames;
  return frames;
}

// a codec works when a short video in it reads back with all its frames
bool writes_and_reads_back(const Codec& c) {
  std::error_code error;
  const std::filesystem::path path = std::filesystem::temp_directory_path(error) /
                                     ("tra-video-probe-" + std::to_string(::getpid()) + c.extension);
  if (error) return false;
  constexpr int kFrames = 3;
  {
    cv::VideoWriter writer(path.string(), cv::CAP_FFMPEG, fourcc_of(c), 10, cv::Size(32, 32));
    if (!writer.isOpened()) return false;
    for (int i = 0; i < kFrames; ++i) writer.write(cv::Mat(32, 32, CV_8UC3, cv::Scalar(40 * i, 90, 160)));
  }
  const bool works = frames_in(path) == kFrames;
  std::filesystem::remove(path, error);
  return works;
}

const Codec* working_codec() {
  static const Codec* const chosen = [] {
    for (const Codec& c : kCodecs) {
      if (writes_and_reads_back(c)) return &c;
    }
    return static_cast<const Codec*>(nullptr);
  }();
  return chosen;
}

}  // namespace

const std::string& working_video_codec() {
  static const std::string name = working_codec() ? working_codec()->name : "";
  return name;
}

VideoWriter::VideoWriter(std::filesystem::path path, double fps, int width, int height)
    : impl_(std::make_unique<Impl>()) {
  impl_->width = width;
  impl_->height = height;
  const Codec* codec = working_codec();
  if (!codec) {
    throw RenderError("video '" + path.string() +
                      "': this OpenCV writes neither H.264 (MP4) nor VP8 (WebM)");
  }
  path.replace_extension(codec->extension);
  impl_->writer.open(path.string(), cv::CAP_FFMPEG, fourcc_of(*codec), fps, cv::Size(width, height));
  if (!impl_->writer.isOpened()) {
    throw RenderError("video '" + path.string() + "': the " + codec->name + " encoder could not open it");
  }
  impl_->path = path;
  impl_->codec = codec->name;
}

VideoWriter::VideoWriter(VideoWriter&&) noexcept = default;
VideoWriter& VideoWriter::operator=(VideoWriter&&) noexcept = default;
VideoWriter::~VideoWriter() = default;

void VideoWriter::write(const Image& frame) {
  if (!impl_->writer.isOpened()) throw RenderError("video '" + impl_->path.string() + "' is closed");
  if (frame.width != impl_->width || frame.height != impl_->height) {
    throw RenderError("video '" + impl_->path.string() + "': frame is " +
                      std::to_string(frame.width) + "x" + std::to_string(frame.height) +
                      ", the video " + std::to_string(impl_->width) + "x" +
                      std::to_string(impl_->height));
  }
  impl_->writer.write(as_bgr(frame));
  ++impl_->frames;
}

void VideoWriter::close() {
  if (!impl_->writer.isOpened()) return;
  impl_->writer.release();
  const int read_back = frames_in(impl_->path);
  if (read_back != impl_->frames) {
    throw RenderError("video '" + impl_->path.string() + "' is incomplete: " +
                      std::to_string(impl_->frames) + " frames written, " +
                      (read_back < 0 ? std::string("none readable") : std::to_string(read_back) + " read back") +
                      " (is the disk full?)");
  }
}
const std::filesystem::path& VideoWriter::path() const { return impl_->path; }
const std::string& VideoWriter::codec() const { return impl_->codec; }
int VideoWriter::frames() const { return impl_->frames; }

Image contact_sheet(const std::vector<Image>& frames, int columns,
                    const std::vector<std::string>& captions) {
  if (frames.empty() || columns < 1) throw RenderError("contact sheet: no frames");
  const int w = frames[0].width, h = frames[0].height;
  const int rows = (static_cast<int>(frames.size()) + columns - 1) / columns;
  cv::Mat sheet(rows * h, columns * w, CV_8UC3, cv::Scalar(30, 30, 30));
  for (std::size_t i = 0; i < frames.size(); ++i) {
    if (frames[i].width != w || frames[i].height != h) {
      throw RenderError("contact sheet: frame " + std::to_string(i) + " is not " +
                        std::to_string(w) + "x" + std::to_string(h));
    }
    const int r = static_cast<int>(i) / columns, c = static_cast<int>(i) % columns;
    cv::Mat tile = sheet(cv::Rect(c * w, r * h, w, h));
    cv::Mat(h, w, CV_8UC3, const_cast<std::uint8_t*>(frames[i].rgb.data())).copyTo(tile);
    if (i < captions.size()) {
      const double scale = std::max(0.35, w / 640.0);
      cv::putText(tile, captions[i], cv::Point(6, static_cast<int>(18 * scale / 0.5)),
                  cv::FONT_HERSHEY_SIMPLEX, scale, cv::Scalar(0, 0, 0), 3, cv::LINE_AA);
      cv::putText(tile, captions[i], cv::Point(6, static_cast<int>(18 * scale / 0.5)),
                  cv::FONT_HERSHEY_SIMPLEX, scale, cv::Scalar(255, 255, 255), 1, cv::LINE_AA);
    }
  }
  Image out;
  out.width = sheet.cols;
  out.height = sheet.rows;
  out.rgb.assign(sheet.data, sheet.data + sheet.total() * 3);
  return out;
}

Image episode_sheet(const std::vector<Image>& frames, const std::vector<std::string>& captions,
                    int tiles, int columns) {
  std::vector<Image> picked;
  std::vector<std::string> picked_captions;
  const std::size_t count = std::min(static_cast<std::size_t>(std::max(tiles, 1)), frames.size());
  for (std::size_t i = 0; i < count; ++i) {
    const std::size_t k = count == 1 ? 0 : i * (frames.size() - 1) / (count - 1);
    picked.push_back(frames[k]);
    if (k < captions.size()) picked_captions.push_back(captions[k]);
  }
  return contact_sheet(picked, columns, picked_captions);
}

}  // namespace tra::sim
