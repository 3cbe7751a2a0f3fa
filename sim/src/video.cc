#include "sim/video.h"

#include <algorithm>

#include <opencv2/imgproc.hpp>
#include <opencv2/videoio.hpp>

#include "sim/error.h"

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

VideoWriter::VideoWriter(std::filesystem::path path, double fps, int width, int height)
    : impl_(std::make_unique<Impl>()) {
  struct Choice {
    const char* fourcc;
    const char* extension;
    const char* codec;
  };
  impl_->width = width;
  impl_->height = height;
  for (const Choice c : {Choice{"avc1", ".mp4", "h264"}, Choice{"VP80", ".webm", "vp8"}}) {
    path.replace_extension(c.extension);
    impl_->writer.open(path.string(), cv::CAP_FFMPEG,
                       cv::VideoWriter::fourcc(c.fourcc[0], c.fourcc[1], c.fourcc[2], c.fourcc[3]),
                       fps, cv::Size(width, height));
    if (impl_->writer.isOpened()) {
      impl_->path = path;
      impl_->codec = c.codec;
      return;
    }
  }
  throw RenderError("video '" + path.string() + "': no H.264 or VP8 encoder could open it");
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

void VideoWriter::close() { impl_->writer.release(); }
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
