#include "sim/render/image.h"

#include <cstddef>
#include <filesystem>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <string>
#include <system_error>
#include <vector>

#include "sim/base/error.h"

namespace tra::sim {

void write_png(const Image& image, const std::string& path) {
  const std::size_t expected = 3 * static_cast<std::size_t>(image.width > 0 ? image.width : 0) *
                               static_cast<std::size_t>(image.height > 0 ? image.height : 0);
  if (image.width <= 0 || image.height <= 0 || image.rgb.size() != expected) {
    throw RenderError("cannot write PNG '" + path + "': malformed image " +
                      std::to_string(image.width) + "x" + std::to_string(image.height) + " with " +
                      std::to_string(image.rgb.size()) + " bytes (expected " +
                      std::to_string(expected) + ")");
  }
  // opencv wants BGR; the wrapper only reads image.rgb
  const cv::Mat rgb(image.height, image.width, CV_8UC3,
                    const_cast<std::uint8_t*>(image.rgb.data()));
  cv::Mat bgr;
  cv::cvtColor(rgb, bgr, cv::COLOR_RGB2BGR);
  bool written = false;
  std::string reason = "the file could not be opened or encoded";
  try {
    written = cv::imwrite(path, bgr, {cv::IMWRITE_PNG_COMPRESSION, 1});
  } catch (const cv::Exception& e) {
    reason = e.what();
  }
  if (!written) {
    throw RenderError("cannot write PNG '" + path + "': " + reason);
  }
}

Image read_png(const std::string& path) {
  std::error_code error;
  if (!std::filesystem::is_regular_file(path, error)) {
    throw RenderError("cannot read PNG '" + path + "': no such file");
  }
  cv::Mat bgr;
  std::string reason = "the file is unreadable or not a decodable image";
  try {
    bgr = cv::imread(path, cv::IMREAD_COLOR);
  } catch (const cv::Exception& e) {
    reason = e.what();
  }
  if (bgr.empty()) {
    throw RenderError("cannot read PNG '" + path + "': " + reason);
  }
  Image image;
  image.width = bgr.cols;
  image.height = bgr.rows;
  image.rgb.resize(3 * static_cast<std::size_t>(bgr.cols) * static_cast<std::size_t>(bgr.rows));
  cv::Mat rgb(bgr.rows, bgr.cols, CV_8UC3, image.rgb.data());
  cv::cvtColor(bgr, rgb, cv::COLOR_BGR2RGB);
  return image;
}

}  // namespace tra::sim
