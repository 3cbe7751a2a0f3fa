#include "policies/remote_policy.h"

#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <cctype>
#include <cmath>
#include <cstring>
#include <fstream>
#include <map>
#include <optional>
#include <stdexcept>
#include <thread>

#include "base/args.h"
#include "base/utf8.h"
#include "net/ws_client.h"
#include "policies/openpi_policy.h"
#include "sim/episodes/object_state.h"

namespace tra::station {
namespace {

using nlohmann::json;

// an action, or an image a server sends back, is far smaller
constexpr std::size_t kMaxAnswerBytes = 64 * 1024 * 1024;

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

  void interrupt() override { interrupted_ = true; }

  void condition_on_instruction(const std::string& instruction) override {
    interrupted_ = false;
    instruction_ = instruction;
    step_ = 0;
    if (options_.protocol == "octo") post("/reset", {{"instruction", instruction}});
  }

  void condition_on_goal(const sim::World& goal) override {
    if (options_.protocol != "octo") {
      throw std::invalid_argument("remote policy '" + options_.name + "' (" + options_.protocol +
                                  ") takes instructions, not goals");
    }
    interrupted_ = false;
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
    interrupted_ = false;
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
    sim::Action action{};
    try {
      action = action_of_answer(answer);
    } catch (const std::invalid_argument& e) {
      throw std::runtime_error(where() + " answered " + e.what());
    }
    // a motion past the limits is clipped to them, as a robot's controller would
    return sim::clamp_motion(action, world.options().action_limits);
  }

 private:
  std::string url(const std::string& endpoint) const {
    return "http://" + options_.host + ":" + std::to_string(options_.port) + options_.base + endpoint;
  }
  std::string where() const { return "remote policy '" + options_.name + "' (" + url("") + ")"; }
  std::map<std::string, std::string> headers() const {
    std::map<std::string, std::string> h = {{"Content-Type", "application/json"}};
    if (!options_.token.empty()) h["Authorization"] = "Bearer " + options_.token;
    return h;
  }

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
      if (interrupted_)
        throw std::runtime_error(where() + ": " + endpoint + " interrupted (the episode ended)");
      HttpResult result;
      try {
        result = http_request(options_.host, options_.port, options_.base + endpoint, "POST", text,
                              headers(), options_.timeout, &interrupted_, kMaxAnswerBytes);
      } catch (const std::exception& e) {
        if (interrupted_)
          throw std::runtime_error(where() + ": " + endpoint + " interrupted (the episode ended)");
        failure = e.what();
        continue;
      }
      if (result.status >= 500) {
        failure = "HTTP " + std::to_string(result.status) + ": " + shown(result.body);
        continue;
      }
      if (result.status != 200) {
        throw std::runtime_error(where() + " answered " + endpoint + " with HTTP " +
                                 std::to_string(result.status) + ": " + shown(result.body));
      }
      const json answer = json::parse(result.body, nullptr, false);
      if (answer.is_discarded()) {
        throw std::runtime_error(where() + " answered " + endpoint + " with what is not JSON: " +
                                 shown(result.body));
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
  std::atomic<bool> interrupted_{false};
};

}  // namespace

std::optional<bool> keeps_sessions(const RemotePolicyOptions& options) {
  // every openpi observation carries its conditioning, and each episode has its own connection
  if (options.protocol == "openpi") return true;
  HttpResult result;
  try {
    std::map<std::string, std::string> headers;
    if (!options.token.empty()) headers["Authorization"] = "Bearer " + options.token;
    result = http_request(options.host, options.port, options.base + "/info", "GET", "", headers,
                          options.timeout, nullptr, kMaxAnswerBytes);
  } catch (const std::exception&) {
    return std::nullopt;
  }
  if (result.status != 200) return false;
  const json info = json::parse(result.body, nullptr, false);
  return info.is_object() && info.value("sessions", false) == true;
}

RemotePolicyOptions parse_remote_policy(const std::string& spec) {
  const auto fail = [&](const std::string& why) {
    return std::invalid_argument(
        "--remote-policy '" + spec + "': " + why +
        " (expected PROTOCOL:http://HOST[:PORT][/BASE][,name=N]"
        "[,timeout=SECONDS][,retries=R][,image=SIDE][,token-file=PATH], "
        "PROTOCOL openvla or octo; or openpi:ws://HOST[:PORT][/PATH][,...])");
  };
  RemotePolicyOptions o;
  std::vector<std::string> parts = split_list(spec, ',');
  if (parts.empty()) throw fail("empty");
  const std::string& head = parts.front();
  const auto colon = head.find(':');
  if (colon == std::string::npos) throw fail("no protocol");
  o.protocol = head.substr(0, colon);
  if (o.protocol != "openvla" && o.protocol != "octo" && o.protocol != "openpi") {
    throw fail("unknown protocol '" + o.protocol + "'");
  }
  std::string url = head.substr(colon + 1);
  // openpi's server speaks WebSocket, the others HTTP
  const std::string scheme = o.protocol == "openpi" ? "ws" : "http";
  if (url.rfind(scheme + "s://", 0) == 0) {
    throw fail(scheme + "s is not supported; use " + scheme + " on a trusted network");
  }
  if (url.rfind(scheme + "://", 0) != 0) throw fail("the URL must begin with " + scheme + "://");
  url = url.substr(scheme.size() + 3);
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
    } else if (key == "token-file") {
      std::ifstream in(value);
      std::string line;
      if (!in || !std::getline(in, line)) throw fail("token-file '" + value + "' cannot be read");
      while (!line.empty() && std::isspace(static_cast<unsigned char>(line.back())))
        line.pop_back();
      if (line.empty()) throw fail("token-file '" + value + "' holds no token");
      o.token = line;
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
  if (options.protocol == "openpi") return openpi_policy(options, renderer);
  return std::make_unique<RemotePolicy>(options, renderer);
}

}  // namespace tra::station
