#include "policies/openpi_protocol.h"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <stdexcept>
#include <string>

#include "base/utf8.h"
#include "policies/remote_protocol.h"

namespace tra::station::openpi {

using nlohmann::json;

namespace {

// How map keys are rewritten on the way through: a msgpack_numpy key is bin (b"__ndarray__"),
// which nlohmann's reader refuses as a key and its writer never makes.
enum class KeyMode { kBinKeysToStr, kNdarrayKeysToBin };

// Walks one msgpack message, checking every length against the end, the nesting depth and the
// key types before nlohmann's recursive reader sees it, and copies it with its keys rewritten.
class Transcoder {
 public:
  Transcoder(std::string_view in, KeyMode mode) : in_(in), mode_(mode) { out_.reserve(in.size()); }

  std::string run() {
    value(0, Role::kValue);
    if (at_ != in_.size()) {
      throw std::invalid_argument("not msgpack: " + std::to_string(in_.size() - at_) +
                                  " bytes after the message's end at byte " + std::to_string(at_));
    }
    return std::move(out_);
  }

 private:
  enum class Role { kValue, kKey, kNdarrayKey };

  [[noreturn]] void fail(const std::string& what, std::size_t where) const {
    throw std::invalid_argument("not msgpack: " + what + " at byte " + std::to_string(where) +
                                " (of " + std::to_string(in_.size()) + ")");
  }
  void need(std::uint64_t bytes, std::size_t start) const {
    if (bytes > in_.size() - at_) fail("a value running past the end", start);
  }
  std::uint64_t read_big_endian(int width, std::size_t start) {
    need(static_cast<std::uint64_t>(width), start);
    std::uint64_t n = 0;
    for (int i = 0; i < width; ++i) n = (n << 8) | static_cast<std::uint8_t>(in_[at_++]);
    return n;
  }
  void copy_from(std::size_t start, std::uint64_t payload) {
    need(payload, start);
    at_ += static_cast<std::size_t>(payload);
    out_.append(in_.substr(start, at_ - start));
  }
  static void append_big_endian(std::string& out, std::uint64_t n, int width) {
    for (int i = width - 1; i >= 0; --i) out.push_back(static_cast<char>((n >> (8 * i)) & 0xff));
  }

  void value(int depth, Role role) {
    const std::size_t start = at_;
    need(1, start);
    const auto b = static_cast<std::uint8_t>(in_[at_]);
    // str (fixstr, str8/16/32) and bin (bin8/16/32): a length, then that many bytes
    const bool fixstr = (b & 0xe0) == 0xa0;
    const bool str = fixstr || (b >= 0xd9 && b <= 0xdb);
    const bool bin = b >= 0xc4 && b <= 0xc6;
    if (role != Role::kValue && !str && !bin) fail("a map key that is neither str nor bin", start);
    if (str || bin) {
      ++at_;
      const int width = fixstr ? 0 : 1 << (bin ? b - 0xc4 : b - 0xd9);
      const std::uint64_t length = fixstr ? (b & 0x1f) : read_big_endian(width, start);
      need(length, start);
      const bool to_str = role == Role::kKey && bin && mode_ == KeyMode::kBinKeysToStr;
      const bool to_bin = role == Role::kNdarrayKey && str;
      if (to_str || to_bin) {
        // str8/16/32 and bin8/16/32 have the same length widths; a fixstr becomes bin8
        const int w = std::max(width, 1);
        out_.push_back(static_cast<char>((to_str ? 0xd9 : 0xc4) + (w == 1 ? 0 : w == 2 ? 1 : 2)));
        append_big_endian(out_, length, w);
        last_text_ = in_.substr(at_, static_cast<std::size_t>(length));
        out_.append(last_text_);
        at_ += static_cast<std::size_t>(length);
      } else {
        last_text_ = in_.substr(at_, static_cast<std::size_t>(length));
        copy_from(start, length);
      }
      return;
    }
    ++at_;
    if (b <= 0x7f || b >= 0xe0 || b == 0xc0 || b == 0xc2 || b == 0xc3) return copy_from(start, 0);
    if (b >= 0x80 && b <= 0x9f) return container(depth, start, b <= 0x8f, b & 0x0f);
    switch (b) {
      case 0xc7:  // ext8/16/32: a length, a type byte, the data
      case 0xc8:
      case 0xc9: {
        const std::uint64_t length = read_big_endian(1 << (b - 0xc7), start);
        return copy_from(start, length + 1);
      }
      case 0xca:  // float32, float64
        return copy_from(start, 4);
      case 0xcb:
        return copy_from(start, 8);
      case 0xcc:  // uint8..64, int8..64
      case 0xcd:
      case 0xce:
      case 0xcf:
        return copy_from(start, 1u << (b - 0xcc));
      case 0xd0:
      case 0xd1:
      case 0xd2:
      case 0xd3:
        return copy_from(start, 1u << (b - 0xd0));
      case 0xd4:  // fixext 1..16: a type byte, the data
      case 0xd5:
      case 0xd6:
      case 0xd7:
      case 0xd8:
        return copy_from(start, 1 + (1u << (b - 0xd4)));
      case 0xdc:  // array16/32, map16/32
      case 0xdd:
        return container(depth, start, false, read_big_endian(b == 0xdc ? 2 : 4, start));
      case 0xde:
      case 0xdf:
        return container(depth, start, true, read_big_endian(b == 0xde ? 2 : 4, start));
      default:
        fail("the byte 0xc1, which begins no msgpack type", start);
    }
  }

  // an array or a map of `count` entries whose header ends at at_
  void container(int depth, std::size_t start, bool map, std::uint64_t count) {
    if (depth >= kMaxDepth) {
      fail("nesting deeper than " + std::to_string(kMaxDepth) + " maps and arrays", start);
    }
    out_.append(in_.substr(start, at_ - start));
    if (!map) {
      // each entry takes a byte at least, so a count past the bytes left ends at the end
      for (std::uint64_t i = 0; i < count; ++i) value(depth + 1, Role::kValue);
      return;
    }
    const std::size_t entries_at = at_, entries_out = out_.size();
    bool ndarray = false;
    for (std::uint64_t i = 0; i < count; ++i) {
      value(depth + 1, Role::kKey);
      if (last_text_ == "__ndarray__") ndarray = true;
      value(depth + 1, Role::kValue);
    }
    if (mode_ != KeyMode::kNdarrayKeysToBin || !ndarray) return;
    // again, its keys as bin
    at_ = entries_at;
    out_.resize(entries_out);
    for (std::uint64_t i = 0; i < count; ++i) {
      value(depth + 1, Role::kNdarrayKey);
      value(depth + 1, Role::kValue);
    }
  }

  std::string_view in_;
  KeyMode mode_;
  std::size_t at_ = 0;
  std::string out_;
  std::string_view last_text_;  // the payload of the last str or bin walked
};

// what a value is, in msgpack's words
std::string kind(const json& v) {
  if (v.is_object()) return "a msgpack map";
  if (v.is_array()) return "a msgpack array";
  if (v.is_string()) return "a msgpack str";
  if (v.is_binary()) return "msgpack bin";
  if (v.is_number_integer()) return "a msgpack int";
  if (v.is_number_float()) return "a msgpack float";
  if (v.is_boolean()) return "a msgpack bool";
  return "msgpack nil";
}

std::string shape_text(const std::vector<std::int64_t>& shape) {
  std::string text = "[";
  for (std::size_t i = 0; i < shape.size(); ++i) {
    if (i) text += ", ";
    text += std::to_string(shape[i]);
  }
  return text + "]";
}

// the largest ndarray read: a 4096 x 4096 RGB image fits
constexpr long long kMaxElements = 1LL << 26;
constexpr std::size_t kMaxDimensions = 8;

// an ndarray's dtype, shape and data, checked against each other
struct Array {
  std::string dtype;
  std::vector<std::int64_t> shape;
  const json::binary_t* data = nullptr;
  long long elements = 1;
};

Array array_of(const json& a) {
  if (!a.is_object() || !a.contains("__ndarray__")) {
    throw std::invalid_argument(
        "expected an ndarray {\"__ndarray__\": true, \"data\", \"dtype\", \"shape\"}, not " +
        kind(a));
  }
  if (!a.contains("data") || !a["data"].is_binary()) {
    throw std::invalid_argument("an ndarray whose \"data\" is " +
                                (a.contains("data") ? kind(a["data"]) : "missing") + ", not bin");
  }
  if (!a.contains("dtype") || !a["dtype"].is_string())
    throw std::invalid_argument("an ndarray without a \"dtype\" str");
  if (!a.contains("shape") || !a["shape"].is_array())
    throw std::invalid_argument("an ndarray without a \"shape\" array");
  Array out;
  out.dtype = utf8_excerpt(a["dtype"].get<std::string>(), 16);
  out.data = &a["data"].get_binary();
  if (a["shape"].size() > kMaxDimensions) {
    throw std::invalid_argument("an ndarray of " + std::to_string(a["shape"].size()) +
                                " dimensions, more than " + std::to_string(kMaxDimensions));
  }
  for (const json& d : a["shape"]) {
    // an unsigned past INT64_MAX reads as negative, and is refused with the rest
    if (!d.is_number_integer() || d.get<long long>() < 0)
      throw std::invalid_argument("an ndarray whose shape is not whole numbers");
    out.shape.push_back(d.get<long long>());
    // checked, so that no product wraps round to a size the data matches
    if (__builtin_mul_overflow(out.elements, static_cast<long long>(out.shape.back()),
                               &out.elements) ||
        out.elements > kMaxElements) {
      throw std::invalid_argument("an ndarray of more than " + std::to_string(kMaxElements) +
                                  " elements");
    }
  }
  std::size_t width = 0;
  if (out.dtype == "|u1") {
    width = 1;
  } else if (out.dtype == "<f4") {
    width = 4;
  } else if (out.dtype == "<f8") {
    width = 8;
  } else {
    throw std::invalid_argument("an ndarray of dtype '" + out.dtype +
                                "' (the station reads |u1, <f4 and <f8)");
  }
  if (out.data->size() != static_cast<std::size_t>(out.elements) * width) {
    throw std::invalid_argument("an ndarray of shape " + shape_text(out.shape) + " and dtype " +
                                out.dtype + " whose data is " + std::to_string(out.data->size()) +
                                " bytes, not " + std::to_string(out.elements * width));
  }
  return out;
}

json ndarray(const std::string& dtype, std::vector<std::int64_t> shape,
             std::vector<std::uint8_t> data) {
  return {{"__ndarray__", true},
          {"data", json::binary(std::move(data))},
          {"dtype", dtype},
          {"shape", std::move(shape)}};
}

// a 7-D vector, finite
std::array<double, 7> seven(const json& array, const std::string& what) {
  const Values v = values_of(array);
  if (v.shape != std::vector<std::int64_t>{7}) {
    throw std::invalid_argument("an array of shape [7] (" + what + "), not " + shape_text(v.shape));
  }
  std::array<double, 7> out{};
  for (std::size_t i = 0; i < 7; ++i) {
    if (!std::isfinite(v.values[i]))
      throw std::invalid_argument("component " + std::to_string(i) + " is not finite");
    out[i] = v.values[i];
  }
  return out;
}

std::vector<double> finite_values(const json& array) {
  const Values v = values_of(array);
  if (v.shape.size() != 1)
    throw std::invalid_argument("an array of shape [N], not " + shape_text(v.shape));
  for (std::size_t i = 0; i < v.values.size(); ++i) {
    if (!std::isfinite(v.values[i]))
      throw std::invalid_argument("component " + std::to_string(i) + " is not finite");
  }
  return v.values;
}

// reads message[key] with `read`, an error beginning with the key
template <class Read>
auto field(const json& message, const char* key, Read read) -> decltype(read(message)) {
  try {
    return read(message[key]);
  } catch (const std::invalid_argument& e) {
    throw std::invalid_argument(std::string("'") + key + "': " + e.what());
  }
}

void append_doubles(std::string& out, const double* values, std::size_t n) {
  out.append(reinterpret_cast<const char*>(values), n * sizeof(double));
}

}  // namespace

std::string pack(const json& message) {
  std::vector<std::uint8_t> bytes = json::to_msgpack(message);
  return Transcoder(std::string_view(reinterpret_cast<const char*>(bytes.data()), bytes.size()),
                    KeyMode::kNdarrayKeysToBin)
      .run();
}

json unpack(std::string_view bytes) {
  const std::string checked = Transcoder(bytes, KeyMode::kBinKeysToStr).run();
  try {
    return json::from_msgpack(checked);
  } catch (const json::exception& e) {
    throw std::invalid_argument(std::string("not msgpack: ") + e.what());
  }
}

json ndarray_of_image(const sim::Image& image) {
  return ndarray("|u1", {image.height, image.width, 3}, image.rgb);
}

json ndarray_of_values(const std::vector<double>& values) {
  std::vector<std::uint8_t> data(values.size() * sizeof(double));
  if (!values.empty()) std::memcpy(data.data(), values.data(), data.size());
  return ndarray("<f8", {static_cast<std::int64_t>(values.size())}, std::move(data));
}

Values values_of(const json& array) {
  Values out;
  if (array.is_array()) {
    for (const json& v : array) {
      if (!v.is_number())
        throw std::invalid_argument("a list of numbers with " + kind(v) + " in it");
      out.values.push_back(v.get<double>());
    }
    out.shape = {static_cast<std::int64_t>(out.values.size())};
    return out;
  }
  const Array a = array_of(array);
  if (a.dtype != "<f4" && a.dtype != "<f8")
    throw std::invalid_argument("an array of dtype <f4 or <f8, not " + a.dtype);
  out.shape = a.shape;
  out.values.resize(static_cast<std::size_t>(a.elements));
  const std::uint8_t* p = a.data->data();
  for (std::size_t i = 0; i < out.values.size(); ++i) {
    if (a.dtype == "<f4") {
      float f;
      std::memcpy(&f, p + 4 * i, 4);
      out.values[i] = f;
    } else {
      std::memcpy(&out.values[i], p + 8 * i, 8);
    }
  }
  return out;
}

sim::Image image_of(const json& array) {
  const Array a = array_of(array);
  if (a.dtype != "|u1") throw std::invalid_argument("an image of dtype |u1, not " + a.dtype);
  if (a.shape.size() != 3 || a.shape[2] != 3 || a.shape[0] < 1 || a.shape[1] < 1 ||
      a.shape[0] > 4096 || a.shape[1] > 4096) {
    throw std::invalid_argument("an image of shape [H, W, 3] (at most 4096 a side), not " +
                                shape_text(a.shape));
  }
  return {static_cast<int>(a.shape[1]), static_cast<int>(a.shape[0]), *a.data};
}

json observation_message(const Observation& o) {
  const auto values = [](const auto& v) {
    return ndarray_of_values(std::vector<double>(v.begin(), v.end()));
  };
  json m = {{"observation/state", values(o.state)}};
  if (o.image) m["observation/image"] = ndarray_of_image(*o.image);
  if (o.wrist_image) m["observation/wrist_image"] = ndarray_of_image(*o.wrist_image);
  if (o.object_state) m["observation/object_state"] = values(*o.object_state);
  if (o.goal_state) {
    m["goal/state"] = values(*o.goal_state);
    if (o.goal_image) m["goal/image"] = ndarray_of_image(*o.goal_image);
    if (o.goal_object_state) m["goal/object_state"] = values(*o.goal_object_state);
  } else {
    m["prompt"] = o.prompt;
  }
  return m;
}

Observation observation_of(const json& message) {
  if (!message.is_object()) {
    throw std::invalid_argument("an observation must be a msgpack map, not " + kind(message));
  }
  const std::string proprio = "x y z roll pitch yaw gripper";
  const auto has = [&](const char* key) { return message.contains(key); };
  Observation o;
  if (!has("observation/state")) throw std::invalid_argument("'observation/state' is missing");
  o.state = field(message, "observation/state", [&](const json& v) { return seven(v, proprio); });
  if (has("observation/image")) o.image = field(message, "observation/image", image_of);
  if (has("observation/wrist_image"))
    o.wrist_image = field(message, "observation/wrist_image", image_of);
  if (has("observation/object_state"))
    o.object_state = field(message, "observation/object_state", finite_values);
  const bool goal = has("goal/state") || has("goal/image") || has("goal/object_state");
  if (has("prompt") && goal) {
    throw std::invalid_argument(
        "an observation with both a \"prompt\" and a goal: give one conditioning");
  }
  if (goal) {
    if (!has("goal/state")) {
      throw std::invalid_argument(
          "'goal/state' is missing (a goal is its state with its image "
          "or its object state)");
    }
    o.goal_state = field(message, "goal/state", [&](const json& v) { return seven(v, proprio); });
    if (has("goal/image")) o.goal_image = field(message, "goal/image", image_of);
    if (has("goal/object_state"))
      o.goal_object_state = field(message, "goal/object_state", finite_values);
    return o;
  }
  if (!has("prompt")) {
    throw std::invalid_argument(
        "an observation without its conditioning: \"prompt\" (an instruction) or \"goal/state\" "
        "with \"goal/image\" or \"goal/object_state\"");
  }
  if (!message["prompt"].is_string()) {
    throw std::invalid_argument("'prompt': an instruction must be a msgpack str, not " +
                                kind(message["prompt"]));
  }
  o.prompt = message["prompt"].get<std::string>();
  if (o.prompt.empty()) throw std::invalid_argument("'prompt' is empty");
  if (valid_utf8(o.prompt) != o.prompt) throw std::invalid_argument("'prompt' is not UTF-8");
  return o;
}

std::string conditioning_key(const Observation& o) {
  if (!o.goal_state) return "prompt:" + o.prompt;
  std::string key = "goal:";
  append_doubles(key, o.goal_state->data(), 7);
  if (o.goal_object_state) {
    key += "objects:";
    append_doubles(key, o.goal_object_state->data(), o.goal_object_state->size());
  }
  if (o.goal_image) {
    key += "image:" + std::to_string(o.goal_image->width) + "x" +
           std::to_string(o.goal_image->height) + ":";
    key.append(o.goal_image->rgb.begin(), o.goal_image->rgb.end());
  }
  return key;
}

json action_message(const std::array<double, 7>& action, double infer_ms) {
  return {{"actions", ndarray_of_values(std::vector<double>(action.begin(), action.end()))},
          {"server_timing", {{"infer_ms", infer_ms}}}};
}

std::array<double, 7> action_of(const json& message) {
  if (!message.is_object())
    throw std::invalid_argument(kind(message) + ", not a map with \"actions\"");
  if (!message.contains("actions")) {
    std::string keys;
    for (const auto& [key, value] : message.items()) keys += (keys.empty() ? "" : ", ") + key;
    throw std::invalid_argument("a map without \"actions\" (its keys: " +
                                utf8_excerpt(keys.empty() ? "none" : keys, 200) + ")");
  }
  Values v;
  try {
    v = values_of(message["actions"]);
  } catch (const std::invalid_argument& e) {
    throw std::invalid_argument(std::string("\"actions\" that are not an action (") + e.what() +
                                ")");
  }
  const bool one = v.shape == std::vector<std::int64_t>{7};
  const bool chunk = v.shape.size() == 2 && v.shape[0] >= 1 && v.shape[1] == 7;
  if (!one && !chunk) {
    throw std::invalid_argument("actions of shape " + shape_text(v.shape) +
                                ", not [7] or [H, 7] (dx dy dz droll dpitch dyaw gripper)");
  }
  // the first row of a chunk; the finite and gripper checks are the HTTP protocols'
  return action_of_answer(json(std::vector<double>(v.values.begin(), v.values.begin() + 7)));
}

void check_metadata(const json& metadata) {
  if (!metadata.is_object())
    throw std::invalid_argument("metadata that is " + kind(metadata) + ", not a map");
  if (!metadata.contains("action_dim")) return;
  const json& dim = metadata["action_dim"];
  if (!dim.is_number_integer() || dim.get<long long>() != 7) {
    throw std::invalid_argument("metadata saying \"action_dim\": " + json_text(dim) +
                                ", where the station acts in 7 (dx dy dz droll dpitch dyaw "
                                "gripper)");
  }
}

std::string hex_excerpt(std::string_view bytes, std::size_t max_bytes) {
  static constexpr char kDigits[] = "0123456789abcdef";
  std::string out;
  for (std::size_t i = 0; i < bytes.size() && i < max_bytes; ++i) {
    const auto b = static_cast<std::uint8_t>(bytes[i]);
    if (i) out += ' ';
    out += kDigits[b >> 4];
    out += kDigits[b & 15];
  }
  if (bytes.size() > max_bytes) out += " ...";
  return out;
}

}  // namespace tra::station::openpi
