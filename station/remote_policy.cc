#include "remote_policy.h"

#include <algorithm>
#include <atomic>
#include <cctype>
#include <cmath>
#include <cstring>
#include <optional>
#include <stdexcept>
#include <thread>

#include <unistd.h>

#include "args.h"
#include "sim/object_state.h"
#include "ws_client.h"

namespace tra::station {
namespace {

using nlohmann::json;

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
    if (at == kBase64 + 64) throw std::invalid_argument("not base64 (a '" + std::string(1, c) + "')");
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

std::string excerpt(const std::string& text) {
  return text.size() > 200 ? text.substr(0, 200) + "..." : text;
}

class RemotePolicy final : public DrivingPolicy {
 public:
  RemotePolicy(RemotePolicyOptions options, sim::RendererOptions renderer)
      : options_(std::move(options)), renderer_options_(renderer) {
    description_ = {options_.name, "remote:" + options_.protocol, "", true, options_.protocol == "octo", false};
  }

  // A name for this client's conditioning on the server, unique across processes and machines
  // sharing it: an octo server keeps what /reset said per session.
  static std::string new_session() {
    static std::atomic<int> made{0};
    char host[256] = "";
    gethostname(host, sizeof host - 1);
    return std::string(host) + "-" + std::to_string(getpid()) + "-" + std::to_string(++made);
  }

  const Description& description() const override { return description_; }

  json listing() const override {
    json conditionings = {"language"};
    if (description_.goals) conditionings.push_back("goal");
    return {{"id", description_.id},
            {"driver", name()},
            {"method", description_.method},
            {"mode", "remote"},
            {"scene", nullptr},
            {"url", url("")},
            {"conditionings", conditionings},
            {"alignment", false},
            {"timeout_s", options_.timeout.count() / 1000.0},
            {"retries", options_.retries}};
  }

  std::string name() const override { return "remote:" + options_.name; }

  void condition_on_instruction(const std::string& instruction) override {
    instruction_ = instruction;
    step_ = 0;
    if (options_.protocol == "octo") post("/reset", {{"instruction", instruction}});
  }

  void condition_on_goal(const sim::World& goal) override {
    if (options_.protocol != "octo") {
      throw std::invalid_argument("remote policy '" + options_.name + "' (" + options_.protocol +
                                  ") takes instructions, not goals");
    }
    instruction_.clear();
    step_ = 0;
    json body = observation(goal);
    json reset = {{"goal", std::move(body)}};
    post("/reset", reset);
  }

  void condition_on_goal_image(const sim::Image& image, const sim::Proprio& proprio) override {
    if (options_.protocol != "octo") {
      throw std::invalid_argument("remote policy '" + options_.name + "' (" + options_.protocol +
                                  ") takes instructions, not goals");
    }
    instruction_.clear();
    step_ = 0;
    post("/reset", {{"goal", {{"image", numpy_image(image)},
                              {"proprio", std::vector<double>(proprio.begin(), proprio.end())},
                              {"step", 0}}}});
  }

  sim::Action act(const sim::World& world) override {
    json body = observation(world);
    if (!instruction_.empty()) body["instruction"] = instruction_;
    const json answer = post(options_.protocol == "octo" ? "/query" : "/act", body);
    ++step_;
    const json& action_json = answer.is_object() && answer.contains("action") ? answer["action"] : answer;
    std::vector<double> values;
    try {
      values = numbers_of(action_json);
    } catch (const std::invalid_argument& e) {
      throw std::runtime_error(where() + " answered what is not an action (" + e.what() +
                               "): " + excerpt(answer.dump()));
    }
    if (values.size() != 7) {
      throw std::runtime_error(where() + " answered an action of " + std::to_string(values.size()) +
                               " numbers, not 7 (dx dy dz droll dpitch dyaw gripper): " +
                               excerpt(answer.dump()));
    }
    sim::Action action{};
    std::copy(values.begin(), values.end(), action.begin());
    if (const int bad = sim::first_non_finite(action); bad >= 0) {
      throw std::runtime_error(where() + " answered an action whose component " +
                               std::to_string(bad) + " is not finite");
    }
    return sim::clamp_motion(action, world.options().action_limits);
  }

 private:
  std::string url(const std::string& endpoint) const {
    return "http://" + options_.host + ":" + std::to_string(options_.port) + options_.base + endpoint;
  }
  std::string where() const { return "remote policy '" + options_.name + "' (" + url("") + ")"; }

  // what the server is sent of a world: its over_shoulder frame, proprio and object state
  json observation(const sim::World& world) {
    if (!renderer_ || rendered_model_ != world.model()) {
      renderer_ = std::make_unique<sim::Renderer>(world.model(), renderer_options_);
      rendered_model_ = world.model();
    }
    const sim::Image frame =
        renderer_->render(world.data(), "over_shoulder", options_.image_size, options_.image_size);
    const sim::Proprio proprio = world.proprio();
    return {{"image", numpy_image(frame)},
            {"proprio", std::vector<double>(proprio.begin(), proprio.end())},
            {"object_state", sim::object_state(world)},
            {"step", step_}};
  }

  // POST with retries on failures to connect, time-outs and 5xx answers
  json post(const std::string& endpoint, json body) {
    body["session"] = session_;
    const std::string text = body.dump();
    std::string failure;
    for (int attempt = 0; attempt <= options_.retries; ++attempt) {
      if (attempt > 0) std::this_thread::sleep_for(std::chrono::milliseconds(100 * attempt));
      HttpResult result;
      try {
        result = http_request(options_.host, options_.port, options_.base + endpoint, "POST", text,
                              {{"Content-Type", "application/json"}}, options_.timeout);
      } catch (const std::exception& e) {
        failure = e.what();
        continue;
      }
      if (result.status >= 500) {
        failure = "HTTP " + std::to_string(result.status) + ": " + excerpt(result.body);
        continue;
      }
      if (result.status != 200) {
        throw std::runtime_error(where() + " answered " + endpoint + " with HTTP " +
                                 std::to_string(result.status) + ": " + excerpt(result.body));
      }
      const json answer = json::parse(result.body, nullptr, false);
      if (answer.is_discarded()) {
        throw std::runtime_error(where() + " answered " + endpoint + " with what is not JSON: " +
                                 excerpt(result.body));
      }
      return answer;
    }
    throw std::runtime_error(where() + ": " + endpoint + " failed " +
                             std::to_string(options_.retries + 1) + " times; the last: " + failure);
  }

  RemotePolicyOptions options_;
  sim::RendererOptions renderer_options_;
  Description description_;
  std::string session_ = new_session();
  std::unique_ptr<sim::Renderer> renderer_;
  const mjModel* rendered_model_ = nullptr;
  std::string instruction_;
  int step_ = 0;
};

}  // namespace

std::optional<bool> keeps_sessions(const RemotePolicyOptions& options) {
  HttpResult result;
  try {
    result = http_request(options.host, options.port, options.base + "/info", "GET", "", {}, options.timeout);
  } catch (const std::exception&) {
    return std::nullopt;
  }
  if (result.status != 200) return false;
  const json info = json::parse(result.body, nullptr, false);
  return info.is_object() && info.value("sessions", false) == true;
}

RemotePolicyOptions parse_remote_policy(const std::string& spec) {
  const auto fail = [&](const std::string& why) {
    return std::invalid_argument("--remote-policy '" + spec + "': " + why +
                                 " (expected PROTOCOL:http://HOST[:PORT][/BASE][,name=N]"
                                 "[,timeout=SECONDS][,retries=R][,image=SIDE], PROTOCOL openvla or octo)");
  };
  RemotePolicyOptions o;
  std::vector<std::string> parts = split_list(spec, ',');
  if (parts.empty()) throw fail("empty");
  const std::string& head = parts.front();
  const auto colon = head.find(':');
  if (colon == std::string::npos) throw fail("no protocol");
  o.protocol = head.substr(0, colon);
  if (o.protocol != "openvla" && o.protocol != "octo") throw fail("unknown protocol '" + o.protocol + "'");
  std::string url = head.substr(colon + 1);
  if (url.rfind("https://", 0) == 0) throw fail("https is not supported; use http on a trusted network");
  if (url.rfind("http://", 0) != 0) throw fail("the URL must begin with http://");
  url = url.substr(7);
  const auto slash = url.find('/');
  std::string authority = url.substr(0, slash);
  o.base = slash == std::string::npos ? "" : url.substr(slash);
  while (!o.base.empty() && o.base.back() == '/') o.base.pop_back();
  const auto port_colon = authority.rfind(':');
  if (port_colon != std::string::npos) {
    const std::string port = authority.substr(port_colon + 1);
    int value = 0;
    try {
      std::size_t used = 0;
      value = std::stoi(port, &used);
      if (used != port.size()) throw std::invalid_argument(port);
    } catch (const std::exception&) {
      throw fail("port '" + port + "' is not a number");
    }
    if (value < 1 || value > 65535) throw fail("port " + port + " is outside 1..65535");
    o.port = static_cast<std::uint16_t>(value);
    authority = authority.substr(0, port_colon);
  }
  if (authority.empty()) throw fail("no host");
  o.host = authority;
  o.name = o.host + "-" + std::to_string(o.port);
  for (std::size_t i = 1; i < parts.size(); ++i) {
    const auto eq = parts[i].find('=');
    if (eq == std::string::npos) throw fail("option '" + parts[i] + "' has no value");
    const std::string key = parts[i].substr(0, eq), value = parts[i].substr(eq + 1);
    if (key == "name") {
      if (!is_safe_name(value)) {
        throw fail("name '" + value + "' must be 1 to 64 letters, digits, '-', '_' or '.' (not first)");
      }
      o.name = value;
    } else if (key == "timeout") {
      o.timeout = std::chrono::milliseconds(static_cast<long long>(
          1000 * parse_real_flag("remote-policy timeout", value, 0.05, 600, "seconds in [0.05, 600]")));
    } else if (key == "retries") {
      o.retries = static_cast<int>(parse_real_flag("remote-policy retries", value, 0, 10, "0 to 10"));
      if (std::to_string(o.retries) != value) throw fail("retries '" + value + "' must be a whole number");
    } else if (key == "image") {
      o.image_size = static_cast<int>(parse_real_flag("remote-policy image", value, 16, 1024, "16 to 1024 pixels"));
    } else {
      throw fail("unknown option '" + key + "'");
    }
  }
  return o;
}

std::unique_ptr<DrivingPolicy> remote_policy(const RemotePolicyOptions& options,
                                             const sim::RendererOptions& renderer) {
  return std::make_unique<RemotePolicy>(options, renderer);
}

json numpy_image(const sim::Image& image) {
  return {{"__numpy__", base64_encode(image.rgb.data(), image.rgb.size())},
          {"dtype", "|u1"},
          {"shape", {image.height, image.width, 3}}};
}

namespace {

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
    throw std::invalid_argument("expected a json_numpy array {\"__numpy__\", \"dtype\", \"shape\"}");
  }
  NumpyArray a;
  a.dtype = array["dtype"].get<std::string>();
  for (const json& d : array["shape"]) {
    if (!d.is_number_integer() || d.get<long long>() < 0) throw std::invalid_argument("a shape of whole numbers");
    a.shape.push_back(d.get<long long>());
    a.elements *= a.shape.back();
  }
  a.bytes = base64_decode(array["__numpy__"].get<std::string>());
  return a;
}

}  // namespace

sim::Image image_of_numpy(const json& array) {
  const NumpyArray a = numpy_of(array);
  if (a.dtype != "|u1" && a.dtype != "uint8") throw std::invalid_argument("an image of dtype |u1, not " + a.dtype);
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
    read(4, [](const std::uint8_t* p) { float f; std::memcpy(&f, p, 4); return static_cast<double>(f); });
  } else if (a.dtype == "<f8" || a.dtype == "float64") {
    read(8, [](const std::uint8_t* p) { double d; std::memcpy(&d, p, 8); return d; });
  } else {
    throw std::invalid_argument("an action of dtype <f4 or <f8, not " + a.dtype);
  }
  return out;
}

}  // namespace tra::station
