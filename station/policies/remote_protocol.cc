#include "policies/remote_protocol.h"

#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <stdexcept>
#include <string>

#include "base/utf8.h"

namespace tra::station {

using nlohmann::json;

namespace {

constexpr char kBase64[] = "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";

std::string base64_encode(const std::uint8_t* data, std::size_t size) {
  std::string out;
  out.reserve((size + 2) / 3 * 4);
  for (std::size_t i = 0; i < size; i += 3) {
    const std::uint32_t n = (std::uint32_t{data[i]} << 16) |
                            (i + 1 < size ? std::uint32_t{data[i + 1]} << 8 : 0u) |
                            (i + 2 < size ? std::uint32_t{data[i + 2]} : 0u);
    out.push_back(kBase64[(n >> 18) & 63]);
    out.push_back(kBase64[(n >> 12) & 63]);
    out.push_back(i + 1 < size ? kBase64[(n >> 6) & 63] : '=');
    out.push_back(i + 2 < size ? kBase64[n & 63] : '=');
  }
  return out;
}

std::vector<std::uint8_t> base64_decode(const std::string& text) {
  std::vector<std::uint8_t> out;
  std::uint32_t bits = 0;
  int count = 0;
  for (const char c : text) {
    if (c == '=' || std::isspace(static_cast<unsigned char>(c))) continue;
    const char* at = std::find(kBase64, kBase64 + 64, c);
    if (at == kBase64 + 64)
      throw std::invalid_argument("not base64 (a '" + std::string(1, c) + "')");
    bits = (bits << 6) | static_cast<std::uint32_t>(at - kBase64);
    if (++count == 4) {
      out.push_back(static_cast<std::uint8_t>(bits >> 16));
      out.push_back(static_cast<std::uint8_t>(bits >> 8));
      out.push_back(static_cast<std::uint8_t>(bits));
      bits = 0;
      count = 0;
    }
  }
  if (count == 1) throw std::invalid_argument("not base64 (a stray character at the end)");
  if (count >= 2) out.push_back(static_cast<std::uint8_t>(bits >> (count == 2 ? 4 : 10)));
  if (count == 3) out.push_back(static_cast<std::uint8_t>(bits >> 2));
  return out;
}

}  // namespace

json numpy_image(const sim::Image& image) {
  return {{"__numpy__", base64_encode(image.rgb.data(), image.rgb.size())},
          {"dtype", "|u1"},
          {"shape", {image.height, image.width, 3}}};
}

namespace {

// the largest json_numpy array read: a 4096 x 4096 RGB image fits
constexpr long long kMaxElements = 1LL << 26;
constexpr std::size_t kMaxDimensions = 8;

// a json_numpy array's bytes, dtype and shape, checked against each other
struct NumpyArray {
  std::vector<std::uint8_t> bytes;
  std::string dtype;
  std::vector<long long> shape;
  long long elements = 1;
};

NumpyArray numpy_of(const json& array) {
  if (!array.is_object() || !array.contains("__numpy__") || !array["__numpy__"].is_string() ||
      !array.contains("dtype") || !array["dtype"].is_string() || !array.contains("shape") ||
      !array["shape"].is_array()) {
    throw std::invalid_argument(
        "expected a json_numpy array {\"__numpy__\", \"dtype\", \"shape\"}");
  }
  NumpyArray a;
  a.dtype = utf8_excerpt(array["dtype"].get<std::string>(), 16);
  if (array["shape"].size() > kMaxDimensions) {
    throw std::invalid_argument("a shape of at most " + std::to_string(kMaxDimensions) +
                                " dimensions");
  }
  for (const json& d : array["shape"]) {
    // an unsigned past INT64_MAX reads as negative, and is refused with the rest
    if (!d.is_number_integer() || d.get<long long>() < 0)
      throw std::invalid_argument("a shape of whole numbers");
    a.shape.push_back(d.get<long long>());
    // checked, so that no product wraps round to a size the bytes match
    if (__builtin_mul_overflow(a.elements, a.shape.back(), &a.elements) ||
        a.elements > kMaxElements) {
      throw std::invalid_argument("an array of at most " + std::to_string(kMaxElements) +
                                  " elements");
    }
  }
  a.bytes = base64_decode(array["__numpy__"].get<std::string>());
  return a;
}

}  // namespace

sim::Image image_of_numpy(const json& array) {
  const NumpyArray a = numpy_of(array);
  if (a.dtype != "|u1" && a.dtype != "uint8")
    throw std::invalid_argument("an image of dtype |u1, not " + a.dtype);
  if (a.shape.size() != 3 || a.shape[2] != 3 || a.shape[0] < 1 || a.shape[1] < 1 ||
      a.shape[0] > 4096 || a.shape[1] > 4096) {
    throw std::invalid_argument("an image of shape [H, W, 3] (at most 4096 a side)");
  }
  if (static_cast<long long>(a.bytes.size()) != a.elements) {
    throw std::invalid_argument("an image of " + std::to_string(a.elements) + " bytes, not " +
                                std::to_string(a.bytes.size()));
  }
  return {static_cast<int>(a.shape[1]), static_cast<int>(a.shape[0]), a.bytes};
}

std::vector<double> numbers_of(const json& value) {
  std::vector<double> out;
  if (value.is_array()) {
    for (const json& v : value) {
      if (!v.is_number()) throw std::invalid_argument("a list of numbers");
      out.push_back(v.get<double>());
    }
    return out;
  }
  const NumpyArray a = numpy_of(value);
  const auto read = [&](std::size_t width, auto convert) {
    if (a.bytes.size() != static_cast<std::size_t>(a.elements) * width) {
      throw std::invalid_argument("an array of " + std::to_string(a.elements) + " " + a.dtype +
                                  " values, not " + std::to_string(a.bytes.size()) + " bytes");
    }
    for (long long i = 0; i < a.elements; ++i) out.push_back(convert(a.bytes.data() + i * width));
  };
  if (a.dtype == "<f4" || a.dtype == "float32") {
    read(4, [](const std::uint8_t* p) {
      float f;
      std::memcpy(&f, p, 4);
      return static_cast<double>(f);
    });
  } else if (a.dtype == "<f8" || a.dtype == "float64") {
    read(8, [](const std::uint8_t* p) {
      double d;
      std::memcpy(&d, p, 8);
      return d;
    });
  } else {
    throw std::invalid_argument("an action of dtype <f4 or <f8, not " + a.dtype);
  }
  return out;
}

std::array<double, 7> action_of_answer(const json& answer) {
  const auto shown_answer = [&] { return shown(json_text(answer)); };
  const json& action_json =
      answer.is_object() && answer.contains("action") ? answer["action"] : answer;
  std::vector<double> values;
  try {
    values = numbers_of(action_json);
  } catch (const std::invalid_argument& e) {
    throw std::invalid_argument("what is not an action (" + std::string(e.what()) +
                                "): " + shown_answer());
  }
  if (values.size() != 7) {
    throw std::invalid_argument(
        "an action of " + std::to_string(values.size()) +
        " numbers, not 7 (dx dy dz droll dpitch dyaw gripper): " + shown_answer());
  }
  std::array<double, 7> action{};
  std::copy(values.begin(), values.end(), action.begin());
  for (std::size_t i = 0; i < 7; ++i) {
    if (!std::isfinite(action[i])) {
      throw std::invalid_argument("an action whose component " + std::to_string(i) +
                                  " is not finite");
    }
  }
  // a gripper is a fraction open: outside [0, 1] (2.0, 1e308) the server is wrong, not fast
  if (!(action[6] >= 0.0 && action[6] <= 1.0)) {
    throw std::invalid_argument("a gripper command of " + json(action[6]).dump() +
                                ", outside [0, 1] (0 closed, 1 open)");
  }
  return action;
}

}  // namespace tra::station
