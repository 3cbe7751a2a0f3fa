#pragma once

// Pixel helpers shared by the rendering tests.

#include <cstddef>
#include <cstdint>

#include "sim/render/image.h"

namespace tra::sim::test {

/// The RGB triple at (column, row), rows top to bottom.
inline const std::uint8_t* pixel_at(const Image& image, int column, int row) {
  return image.rgb.data() + 3 * (static_cast<std::size_t>(row) * image.width + column);
}

/// Variance of the per-pixel grey level (mean of R, G, B); 0 for a uniform frame.
inline double grey_variance(const Image& image) {
  double sum = 0;
  double sum_squares = 0;
  const std::size_t n = image.rgb.size() / 3;
  for (std::size_t i = 0; i < n; ++i) {
    const double grey = (image.rgb[3 * i] + image.rgb[3 * i + 1] + image.rgb[3 * i + 2]) / 3.0;
    sum += grey;
    sum_squares += grey * grey;
  }
  const double mean = sum / n;
  return sum_squares / n - mean * mean;
}

}  // namespace tra::sim::test
