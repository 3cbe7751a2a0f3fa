#pragma once
// Checks of what station/remote_protocol.h reads, shared by the policy-serve and remote-answer
// targets: an image image_of_numpy accepts is well formed and comes back unchanged through
// numpy_image; numbers_of gives as many numbers as the array holds. Each broken promise is an
// abort() (a finding); the std::invalid_argument a refusal throws is the caller's to catch.

#include <cstddef>
#include <cstdlib>
#include <vector>

#include <nlohmann/json.hpp>

#include "policies/remote_protocol.h"

namespace tra::fuzz {

/// image_of_numpy(value), checked; throws its std::invalid_argument.
inline sim::Image checked_image(const nlohmann::json& value) {
  sim::Image image = station::image_of_numpy(value);
  if (image.width < 1 || image.height < 1 || image.width > 4096 || image.height > 4096) std::abort();
  if (image.rgb.size() != 3 * static_cast<std::size_t>(image.width) * static_cast<std::size_t>(image.height)) {
    std::abort();
  }
  // what the station sends is what policy-serve reads back
  const sim::Image back = station::image_of_numpy(station::numpy_image(image));
  if (back.width != image.width || back.height != image.height || back.rgb != image.rgb) std::abort();
  return image;
}

/// numbers_of(value), checked: a list gives one number each, a json_numpy array the product of
/// its shape (at most 2^26); throws its std::invalid_argument.
inline std::vector<double> checked_numbers(const nlohmann::json& value) {
  std::vector<double> numbers = station::numbers_of(value);
  if (value.is_array()) {
    if (numbers.size() != value.size()) std::abort();
  } else {
    unsigned __int128 elements = 1;
    for (const auto& d : value.at("shape")) {
      if (!d.is_number_integer()) std::abort();
      const long long n = d.get<long long>();
      if (n < 0) std::abort();
      elements *= static_cast<unsigned __int128>(n);
      if (elements > (1u << 26)) std::abort();
    }
    if (numbers.size() != static_cast<std::size_t>(elements)) std::abort();
  }
  return numbers;
}

}  // namespace tra::fuzz
