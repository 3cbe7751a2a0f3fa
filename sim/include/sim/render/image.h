#pragma once

#include <cstdint>
#include <string>
#include <vector>

namespace tra::sim {

/// An 8-bit RGB image. Pixels are stored row by row, rows from the top of the picture to the
/// bottom, each row left to right, three bytes (red, green, blue) per pixel, no padding: the
/// pixel at (column, row) starts at byte `3 * (row * width + column)`. A well-formed image has
/// `rgb.size() == 3 * width * height`. Copyable and movable like any value type.
struct Image {
  /// Width in pixels.
  int width = 0;
  /// Height in pixels.
  int height = 0;
  /// Pixel bytes, `3 * width * height` of them, top row first.
  std::vector<std::uint8_t> rgb;
};

/// Writes `image` to `path` as a lossless 8-bit RGB PNG, replacing any file there. Throws
/// RenderError naming the path when the image is malformed (non-positive size, or `rgb` not
/// `3 * width * height` bytes) or the file cannot be encoded or written.
void write_png(const Image& image, const std::string& path);

/// Reads the image file at `path` (PNG, or any other format OpenCV decodes) as 8-bit RGB; grey
/// or alpha images are converted to RGB. Throws RenderError naming the path when the file is
/// missing or cannot be decoded.
Image read_png(const std::string& path);

}  // namespace tra::sim
