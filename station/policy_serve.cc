// `station policy-serve CKPT [--host H] [--port P]`: a trained checkpoint behind the remote policy
// protocols (API.md, "Remote policies"), so that a station, a Python script or another robot can
// drive with it over HTTP: OpenVLA's POST /act, Octo-style POST /reset + POST /query, GET /info.

#include <algorithm>
#include <cstdint>
#include <cstdio>
#include <map>
#include <memory>
#include <optional>
#include <string>
#include <utility>

#include <boost/asio.hpp>
#include <boost/beast.hpp>
#include <nlohmann/json.hpp>

#include "args.h"
#include "commands.h"
#include "policy/policy.h"
#include "remote_policy.h"
#include "sim/object_state.h"
#include "sim/scene.h"
#include "sim/world.h"

namespace tra::station {
namespace {

namespace asio = boost::asio;
namespace beast = boost::beast;
namespace http = beast::http;
using tcp = asio::ip::tcp;
using nlohmann::json;

// a request the client got wrong: 400 with its message
struct BadRequest : std::invalid_argument {
  using std::invalid_argument::invalid_argument;
};

// The served checkpoint: one policy per client session, each with its own conditioning, so that
// clients sharing the server (an evaluation's workers) do not condition each other's episodes. A
// request names its session with "session"; one without belongs to the default session. Requests
// are answered one at a time (the io_context has one thread), so no policy is called concurrently.
class Served {
 public:
  static constexpr std::size_t kMaxSessions = 64;

  explicit Served(std::string checkpoint) : checkpoint_(std::move(checkpoint)) {
    Session& first = sessions_[""];
    first.policy = policy::Policy::load(checkpoint_);
    info_ = first.policy->info();
    object_state_size_ = sim::object_state(sim::World(sim::load_scene(info_.scene))).size();
  }

  json info() const {
    return {{"id", info_.id},
            {"method", policy::to_string(info_.config.method)},
            {"mode", policy::to_string(info_.config.mode)},
            {"scene", info_.scene},
            {"frame_size", info_.frame_size},
            {"object_state_size", object_state_size_},
            {"language", policy::takes_language(info_.config.method)},
            {"goals", policy::takes_goals(info_.config.method)},
            {"sessions", true},
            {"max_sessions", kMaxSessions},
            {"endpoints", {"POST /act", "POST /reset", "POST /query", "GET /info"}}};
  }

  // OpenVLA's /act: the instruction comes with every observation
  json act(const json& body) {
    Session& s = session(body);
    const std::string instruction = text_field(body, "instruction");
    if (instruction != s.instruction || s.policy->conditioning() != "language") condition(s, instruction);
    return action_json(action(s, body));
  }

  json reset(const json& body) {
    Session& s = session(body);
    if (body.contains("instruction")) {
      condition(s, text_field(body, "instruction"));
    } else if (body.contains("goal")) {
      const json& goal = body["goal"];
      if (!goal.is_object()) throw BadRequest("'goal' must be an observation object");
      try {
        if (info_.config.mode == policy::ObservationMode::kPixels) {
          s.policy->condition_on_goal_image(image_field(goal), proprio_field(goal));
        } else {
          s.policy->condition_on_goal(proprio_field(goal), numbers_field(goal, "object_state"));
        }
      } catch (const std::invalid_argument& e) {
        throw BadRequest(e.what());
      }
      s.instruction.clear();
    } else {
      throw BadRequest("/reset takes {\"instruction\": TEXT} or {\"goal\": OBSERVATION}");
    }
    return {{"ok", true}, {"conditioning", s.policy->conditioning()}};
  }

  json query(const json& body) { return {{"action", action_json(action(session(body), body))}}; }

 private:
  struct Session {
    std::unique_ptr<policy::Policy> policy;
    std::string instruction;  // what an /act client last conditioned it on
    std::uint64_t last_used = 0;
  };

  // the request's session, loading a policy for a new one (and forgetting the least recently
  // used session beyond kMaxSessions)
  Session& session(const json& body) {
    std::string id;
    if (body.contains("session")) {
      if (!body["session"].is_string()) throw BadRequest("'session' must be a string");
      id = body["session"].get<std::string>();
      if (id.size() > 200) throw BadRequest("'session' is longer than 200 characters");
    }
    auto found = sessions_.find(id);
    if (found == sessions_.end()) {
      if (sessions_.size() >= kMaxSessions) {
        sessions_.erase(std::min_element(sessions_.begin(), sessions_.end(), [](const auto& a, const auto& b) {
          return a.second.last_used < b.second.last_used;
        }));
      }
      found = sessions_.emplace(id, Session{policy::Policy::load(checkpoint_), "", 0}).first;
    }
    found->second.last_used = ++clock_;
    return found->second;
  }

  static void condition(Session& s, const std::string& instruction) {
    try {
      s.policy->condition_on_instruction(instruction);
    } catch (const std::invalid_argument& e) {
      throw BadRequest(e.what());
    }
    s.instruction = instruction;
  }

  sim::Action action(Session& s, const json& body) {
    if (s.policy->conditioning().empty()) {
      throw BadRequest("not conditioned yet: POST /reset with an instruction or a goal first");
    }
    const bool pixels = info_.config.mode == policy::ObservationMode::kPixels;
    std::optional<sim::Image> frame;
    if (pixels) frame = image_field(body);
    const std::vector<double> objects = pixels ? std::vector<double>{} : numbers_field(body, "object_state");
    try {
      return s.policy->act(proprio_field(body), objects, frame ? &*frame : nullptr, limits_);
    } catch (const std::invalid_argument& e) {
      throw BadRequest(e.what());
    }
  }

  static json action_json(const sim::Action& a) { return json(std::vector<double>(a.begin(), a.end())); }

  static std::string text_field(const json& body, const char* name) {
    if (!body.contains(name) || !body[name].is_string()) {
      throw BadRequest(std::string("'") + name + "' must be a string");
    }
    return body[name].get<std::string>();
  }
  static std::vector<double> numbers_field(const json& body, const char* name) {
    if (!body.contains(name)) throw BadRequest(std::string("'") + name + "' is missing");
    try {
      return numbers_of(body[name]);
    } catch (const std::invalid_argument& e) {
      throw BadRequest(std::string("'") + name + "': " + e.what());
    }
  }
  static sim::Proprio proprio_field(const json& body) {
    const std::vector<double> values = numbers_field(body, "proprio");
    if (values.size() != 7) {
      throw BadRequest("'proprio' must hold 7 numbers (x y z roll pitch yaw gripper), not " +
                       std::to_string(values.size()));
    }
    sim::Proprio p{};
    std::copy(values.begin(), values.end(), p.begin());
    return p;
  }
  static sim::Image image_field(const json& body) {
    if (!body.contains("image")) throw BadRequest("'image' is missing");
    try {
      return image_of_numpy(body["image"]);
    } catch (const std::invalid_argument& e) {
      throw BadRequest(std::string("'image': ") + e.what());
    }
  }

  std::string checkpoint_;
  policy::CheckpointInfo info_;
  std::size_t object_state_size_ = 0;
  sim::ActionLimits limits_ = sim::WorldOptions{}.action_limits;
  std::map<std::string, Session> sessions_;
  std::uint64_t clock_ = 0;
};

http::response<http::string_body> answer(Served& served, const http::request<http::string_body>& request) {
  http::response<http::string_body> response{http::status::ok, request.version()};
  response.set(http::field::content_type, "application/json");
  response.keep_alive(request.keep_alive());
  const auto reply = [&](http::status status, const json& body) {
    response.result(status);
    response.body() = body.dump();
    response.prepare_payload();
    return response;
  };
  const std::string target(request.target());
  try {
    if (target == "/info" && request.method() == http::verb::get) return reply(http::status::ok, served.info());
    if (target != "/act" && target != "/reset" && target != "/query") {
      return reply(http::status::not_found, {{"error", "no endpoint " + target + " (POST /act, /reset, /query; GET /info)"}});
    }
    if (request.method() != http::verb::post) {
      return reply(http::status::method_not_allowed, {{"error", target + " takes POST"}});
    }
    const json body = json::parse(request.body(), nullptr, false);
    if (!body.is_object()) return reply(http::status::bad_request, {{"error", "the body must be a JSON object"}});
    if (target == "/act") return reply(http::status::ok, served.act(body));
    if (target == "/reset") return reply(http::status::ok, served.reset(body));
    return reply(http::status::ok, served.query(body));
  } catch (const BadRequest& e) {
    return reply(http::status::bad_request, {{"error", e.what()}});
  } catch (const std::exception& e) {
    return reply(http::status::internal_server_error, {{"error", e.what()}});
  }
}

// one client connection: requests answered in turn, each read within 30 s
class Connection : public std::enable_shared_from_this<Connection> {
 public:
  Connection(tcp::socket socket, Served& served) : stream_(std::move(socket)), served_(served) {}
  void read() {
    request_ = {};
    stream_.expires_after(std::chrono::seconds(30));
    http::async_read(stream_, buffer_, request_, [self = shared_from_this()](beast::error_code error, std::size_t) {
      if (error) return;
      auto response = std::make_shared<http::response<http::string_body>>(answer(self->served_, self->request_));
      http::async_write(self->stream_, *response, [self, response](beast::error_code e, std::size_t) {
        if (!e && response->keep_alive()) self->read();
      });
    });
  }

 private:
  beast::tcp_stream stream_;
  Served& served_;
  beast::flat_buffer buffer_;
  http::request<http::string_body> request_;
};

void accept(tcp::acceptor& acceptor, Served& served) {
  acceptor.async_accept([&](beast::error_code error, tcp::socket socket) {
    if (!error) std::make_shared<Connection>(std::move(socket), served)->read();
    accept(acceptor, served);
  });
}

}  // namespace

int run_policy_serve(int argc, char** argv) {
  if (argc < 3 || std::string(argv[2]).rfind("--", 0) == 0) {
    throw std::invalid_argument("name a checkpoint: station policy-serve CKPT [--host H] [--port P]");
  }
  const std::string checkpoint = argv[2];
  Args args(argc, argv, 3, {"host", "port"});
  policy::set_torch_threads(1);
  Served served(checkpoint);
  asio::io_context io{1};
  const std::string host = args.text("host", "127.0.0.1");
  boost::system::error_code error;
  const auto address = asio::ip::make_address(host, error);
  if (error) throw std::invalid_argument("--host: '" + host + "' is not an IP address");
  tcp::acceptor acceptor(io);
  const tcp::endpoint endpoint(address, static_cast<unsigned short>(args.integer("port", 8000, 0, 65535)));
  acceptor.open(endpoint.protocol());
  acceptor.set_option(asio::socket_base::reuse_address(true));
  acceptor.bind(endpoint, error);
  if (error) {
    throw std::runtime_error("policy-serve: cannot listen on " + host + ":" +
                             std::to_string(endpoint.port()) + ": " + error.message());
  }
  acceptor.listen();
  const json info = served.info();
  std::printf("policy-serve %s (%s, %s, scene %s) listening on http://%s:%u: POST /act, /reset, /query; GET /info\n",
              info["id"].get<std::string>().c_str(), info["method"].get<std::string>().c_str(),
              info["mode"].get<std::string>().c_str(), info["scene"].get<std::string>().c_str(),
              host.c_str(), acceptor.local_endpoint().port());
  std::fflush(stdout);
  accept(acceptor, served);
  io.run();
  return 0;
}

}  // namespace tra::station
