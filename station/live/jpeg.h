#pragma once

#include <string>

#include "sim/render/image.h"

namespace tra::station {

/// Encodes an RGB image as baseline JPEG at `quality` (1..100); throws std::invalid_argument
/// for a malformed image.
std::string encode_jpeg(const sim::Image& image, int quality = 80);

}  // namespace tra::station
