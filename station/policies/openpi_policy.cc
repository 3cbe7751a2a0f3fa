#include "policies/openpi_policy.h"

#include <algorithm>
#include <atomic>
#include <chrono>
#include <optional>
#include <stdexcept>
#include <string>
#include <thread>

#include <mujoco/mujoco.h>

#include "base/utf8.h"
#include "net/ws_client.h"
#include "policies/openpi_protocol.h"
#include "sim/episodes/object_state.h"

namespace tra::station {
namespace {

using nlohmann::json;
using Clock = std::chrono::steady_clock;
using std::chrono::milliseconds;

// an action, or the metadata, is far smaller
constexpr std::size_t kMaxAnswerBytes = 64 * 1024 * 1024;
// how much of a server's error text (a Python traceback, its end the telling part) is shown
constexpr std::size_t kErrorTailBytes = 400;

// a failure worth another try on a new connection: connecting, a time-out, a closed connection,
// the server's error frame
struct Transient : std::runtime_error {
  using std::runtime_error::runtime_error;
};

// the end of `text`, cut before a character, with "..." when anything was cut
std::string tail_of(const std::string& text) {
  if (text.size() <= kErrorTailBytes) return valid_utf8(text);
  std::size_t from = text.size() - kErrorTailBytes;
  while (from < text.size() && (static_cast<unsigned char>(text[from]) & 0xc0) == 0x80) ++from;
  return "..." + valid_utf8(std::string_view(text).substr(from));
}

class OpenpiPolicy final : public DrivingPolicy {
 public:
  OpenpiPolicy(RemotePolicyOptions options, sim::RendererOptions renderer)
      : options_(std::move(options)), renderer_options_(renderer) {
    description_ = {options_.name, "remote:openpi", "", true, true, false};
  }

  const Description& description() const override { return description_; }

  json listing() const override {
    return {{"id", description_.id},
            {"driver", name()},
            {"method", description_.method},
            {"mode", "remote"},
            {"scene", nullptr},
            {"url", url()},
            {"conditionings", {"language", "goal"}},
            {"alignment", false},
            {"timeout_s", options_.timeout.count() / 1000.0},
            {"retries", options_.retries}};
  }

  std::string name() const override { return "remote:" + options_.name; }

  void interrupt() override { interrupted_ = true; }

  void condition_on_instruction(const std::string& instruction) override {
    new_episode();
    prompt_ = instruction;
  }

  void condition_on_goal(const sim::World& goal) override {
    new_episode();
    goal_.emplace();
    goal_->image = frame(goal, "over_shoulder");
    const sim::Proprio proprio = goal.proprio();
    std::copy(proprio.begin(), proprio.end(), goal_->state.begin());
    goal_->object_state = sim::object_state(goal);
  }

  void condition_on_goal_image(const sim::Image& image, const sim::Proprio& proprio) override {
    new_episode();
    goal_.emplace();
    goal_->image = image;
    std::copy(proprio.begin(), proprio.end(), goal_->state.begin());
  }

  sim::Action act(const sim::World& world) override {
    openpi::Observation o;
    o.image = frame(world, "over_shoulder");
    if (mj_name2id(world.model(), mjOBJ_CAMERA, "wrist") >= 0)
      o.wrist_image = frame(world, "wrist");
    const sim::Proprio proprio = world.proprio();
    std::copy(proprio.begin(), proprio.end(), o.state.begin());
    o.object_state = sim::object_state(world);
    if (goal_) {
      o.goal_state = goal_->state;
      o.goal_image = goal_->image;
      o.goal_object_state = goal_->object_state;
    } else {
      o.prompt = prompt_;
    }
    const json answer = exchange(openpi::pack(openpi::observation_message(o)));
    sim::Action action{};
    try {
      action = openpi::action_of(answer);
    } catch (const std::invalid_argument& e) {
      throw std::runtime_error(where() + " answered " + e.what());
    }
    // a motion past the limits is clipped to them, as a robot's controller would
    return sim::clamp_motion(action, world.options().action_limits);
  }

 private:
  struct Goal {
    std::optional<sim::Image> image;
    std::array<double, 7> state{};
    std::optional<std::vector<double>> object_state;
  };

  std::string url() const {
    return "ws://" + options_.host + ":" + std::to_string(options_.port) + path();
  }
  std::string path() const { return options_.base.empty() ? "/" : options_.base; }
  std::string where() const { return "remote policy '" + options_.name + "' (" + url() + ")"; }
  std::runtime_error interrupted() const {
    return std::runtime_error(where() + ": an observation interrupted (the episode ended)");
  }

  // a new episode: a new connection, so that nothing the server kept of the last one carries over
  void new_episode() {
    interrupted_ = false;
    connection_.reset();
    prompt_.clear();
    goal_.reset();
  }

  sim::Image frame(const sim::World& world, const char* camera) {
    if (!renderer_ || rendered_model_ != world.model()) {
      renderer_ = std::make_unique<sim::Renderer>(world.model(), renderer_options_);
      rendered_model_ = world.model();
    }
    return renderer_->render(world.data(), camera, options_.image_size, options_.image_size);
  }

  // the observation's answer, with retries on a new connection after transient failures
  json exchange(const std::string& observation) {
    std::string failure;
    for (int attempt = 0; attempt <= options_.retries; ++attempt) {
      // a back-off that an interrupt cuts short
      const auto resume = Clock::now() + milliseconds(100 * attempt);
      while (Clock::now() < resume && !interrupted_) std::this_thread::sleep_for(milliseconds(10));
      if (interrupted_) throw interrupted();
      const auto deadline = Clock::now() + options_.timeout;
      try {
        if (!connection_) connect(deadline);
        try {
          connection_->send_binary(observation, left(deadline), &interrupted_);
        } catch (const std::exception& e) {
          throw Transient(std::string("sending the observation: ") + e.what());
        }
        const WsClient::Message answer = next_message(deadline, "answer");
        if (!answer.binary) throw Transient(server_error(answer.data, deadline));
        return decoded(answer.data, "answered");
      } catch (const Transient& e) {
        connection_.reset();
        if (interrupted_) throw interrupted();
        failure = e.what();
      } catch (...) {
        connection_.reset();
        if (interrupted_) throw interrupted();
        throw;
      }
    }
    const int tries = options_.retries + 1;
    throw std::runtime_error(where() + ": an observation failed " + std::to_string(tries) +
                             (tries == 1 ? " time" : " times") + "; the last: " + failure);
  }

  // opens the connection and reads the server's metadata
  void connect(Clock::time_point deadline) {
    WsClient::Options o;
    o.path = path();
    o.timeout = left(deadline);
    o.cancelled = &interrupted_;
    o.max_message_bytes = kMaxAnswerBytes;
    if (!options_.token.empty()) o.headers["Authorization"] = "Api-Key " + options_.token;
    try {
      connection_ = std::make_unique<WsClient>(options_.host, options_.port, o);
    } catch (const std::exception& e) {
      throw Transient(e.what());
    }
    const WsClient::Message metadata = next_message(deadline, "metadata");
    if (!metadata.binary) throw Transient(server_error(metadata.data, deadline));
    const json m = decoded(metadata.data, "sent as its metadata");
    try {
      openpi::check_metadata(m);
    } catch (const std::invalid_argument& e) {
      throw std::runtime_error(where() + " sent " + e.what());
    }
  }

  milliseconds left(Clock::time_point deadline) const {
    return std::max(milliseconds(1),
                    std::chrono::duration_cast<milliseconds>(deadline - Clock::now()));
  }

  // the next message, read in 20 ms slices so that an interrupt ends the wait
  WsClient::Message next_message(Clock::time_point deadline, const char* what) {
    for (;;) {
      if (interrupted_) throw interrupted();
      if (Clock::now() >= deadline) {
        throw Transient("no " + std::string(what) + " within " +
                        std::to_string(options_.timeout.count()) + " ms");
      }
      if (auto m = connection_->read(std::min(left(deadline), milliseconds(20)))) return *m;
      if (connection_->closed()) {
        throw Transient("the connection closed before the " + std::string(what) + " (" + closing() +
                        ")");
      }
    }
  }

  // how the closed connection ended: "close code 1011 'reason'", or the read's error
  std::string closing() const {
    const int code = connection_->close_code();
    if (code == 0) return "no close frame: " + connection_->close_error();
    const std::string reason = connection_->close_reason();
    return "close code " + std::to_string(code) + (reason.empty() ? "" : " " + quoted_text(reason));
  }

  // what a server's text frame said, with the close that follows it when it comes soon
  std::string server_error(const std::string& text, Clock::time_point deadline) {
    const auto wait_until = std::min(deadline, Clock::now() + milliseconds(500));
    while (!connection_->closed() && Clock::now() < wait_until && !interrupted_) {
      connection_->read(std::min(left(wait_until), milliseconds(20)));
    }
    return "the server's error" +
           (connection_->closed() ? " (then " + closing() + ")" : std::string()) + ": " +
           tail_of(text);
  }

  json decoded(const std::string& bytes, const char* what) const {
    try {
      return openpi::unpack(bytes);
    } catch (const std::invalid_argument& e) {
      throw std::runtime_error(where() + " " + what + " what is " + e.what() +
                               "; its first bytes: " + openpi::hex_excerpt(bytes));
    }
  }

  RemotePolicyOptions options_;
  sim::RendererOptions renderer_options_;
  Description description_;
  std::unique_ptr<sim::Renderer> renderer_;
  const mjModel* rendered_model_ = nullptr;
  std::unique_ptr<WsClient> connection_;
  std::string prompt_;
  std::optional<Goal> goal_;
  std::atomic<bool> interrupted_{false};
};

}  // namespace

std::unique_ptr<DrivingPolicy> openpi_policy(const RemotePolicyOptions& options,
                                             const sim::RendererOptions& renderer) {
  return std::make_unique<OpenpiPolicy>(options, renderer);
}

}  // namespace tra::station
