#include "live/jpeg.h"

#include <stdexcept>
#include <vector>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>


namespace tra::station {

std::string encode_jpeg(const sim::Image& image, int quality) {
  if (image.width <= 0 || image.height <= 0 ||
      image.rgb.size() != static_cast<std::size_t>(3 * image.width * image.height)) {
    throw std::invalid_argument("encode_jpeg: malformed image " + std::to_string(image.width) +
                                "x" + std::to_string(image.height));
  }
  const cv::Mat rgb(image.height, image.width, CV_8UC3, const_cast<std::uint8_t*>(image.rgb.data()));
  thread_local cv::Mat bgr;
  cv::cvtColor(rgb, bgr, cv::COLOR_RGB2BGR);
  thread_local std::vector<std::uint8_t> buffer;
  cv::imencode(".jpg", bgr, buffer, {cv::IMWRITE_JPEG_QUALITY, quality});
  return std::string(buffer.begin(), buffer.end());
}

}  // namespace tra::station
