// `station policy-serve CKPT [--host H] [--port P]`: a trained checkpoint behind the remote policy
// protocols (docs/api.md, "Remote policies"), so that a station, a Python script or another robot can
// drive with it over HTTP: OpenVLA's POST /act, Octo-style POST /reset + POST /query, GET /info.

#include "policies/policy_serve.h"

#include <algorithm>
#include <cmath>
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

#include "base/args.h"
#include "base/utf8.h"
#include "net/busy_connection.h"
#include "net/connection_limits.h"
#include "net/http_target.h"
#include "net/request_guard.h"
#include "policies/remote_policy.h"
#include "policy/policy.h"
#include "sim/episodes/object_state.h"
#include "sim/physics/world.h"
#include "sim/scene/scene.h"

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
    std::vector<double> values;
    try {
      values = numbers_of(body[name]);
    } catch (const std::invalid_argument& e) {
      throw BadRequest(std::string("'") + name + "': " + e.what());
    }
    for (std::size_t i = 0; i < values.size(); ++i) {
      if (!std::isfinite(values[i])) {
        throw BadRequest(std::string("'") + name + "'[" + std::to_string(i) + "] is not finite");
      }
    }
    return values;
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

using Request = http::request<http::string_body>;
using Response = http::response<http::string_body>;

// How policy-serve guards itself, as `station serve` does (request_guard.h): the Host names it
// answers, the token, and its limits.
struct Guard {
  HostAllowList hosts;
  TokenGate token;
  ConnectionCounts connections;
  std::size_t max_body_bytes = 16 * 1024 * 1024;
};

constexpr std::size_t kHeaderLimitBytes = 16 * 1024;
// a client's bytes waiting to be parsed, so that no line grows without end
constexpr std::size_t kReadBufferBytes = 2 * kHeaderLimitBytes;
constexpr auto kHeaderTimeout = std::chrono::seconds(10);
constexpr auto kBodyTimeout = std::chrono::seconds(30);
constexpr auto kIdleTimeout = std::chrono::seconds(60);

Response answer(Served& served, Guard& guard, const Request& request, const std::string& peer) {
  Response response{http::status::ok, request.version()};
  response.set(http::field::content_type, "application/json");
  response.set(http::field::cache_control, "no-store");
  set_protective_headers(response);
  response.keep_alive(request.keep_alive());
  const auto reply = [&](http::status status, const json& body) {
    response.result(status);
    response.body() = json_text(body);
    response.prepare_payload();
    return response;
  };
  const std::string target(request.target());
  try {
    if (const auto why = request_refusal(request, guard.hosts, "http")) {
      return reply(http::status::forbidden, {{"error", *why}});
    }
    using Kind = TokenGate::Verdict::Kind;
    const TokenGate::Verdict verdict =
        guard.token.check_bearer(peer, request[http::field::authorization]);
    if (verdict.kind == Kind::kBackedOff) {
      return reply(http::status::too_many_requests,
                   {{"error", TokenGate::refusal_message(verdict, peer)}});
    }
    if (verdict.kind != Kind::kRight) {
      response.set(http::field::www_authenticate, "Bearer");
      return reply(http::status::unauthorized,
                   {{"error", std::string("this policy server needs its token (Authorization: Bearer T)") +
                                  (verdict.kind == Kind::kWrong ? ": wrong token" : "")}});
    }
    if (target == "/info" && request.method() == http::verb::get) return reply(http::status::ok, served.info());
    if (target != "/act" && target != "/reset" && target != "/query") {
      return reply(http::status::not_found,
                   {{"error", "no endpoint " + quoted_text(target) +
                                  " (POST /act, /reset, /query; GET /info)"}});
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
  } catch (...) {
    return reply(http::status::internal_server_error,
                 {{"error", "the request failed with an unknown exception"}});
  }
}

// one client connection: requests answered in turn, each within the time-outs, its read buffer
// and body bounded; counted against the connection limits while it is open
class Connection : public std::enable_shared_from_this<Connection> {
 public:
  Connection(tcp::socket socket, Served& served, Guard& guard, ConnectionCounts::Slot slot,
             std::string peer)
      : stream_(std::move(socket)),
        served_(served),
        guard_(guard),
        slot_(std::move(slot)),
        peer_(std::move(peer)) {}

  void read(bool first = true) {
    parser_.emplace();
    parser_->body_limit(guard_.max_body_bytes);
    parser_->header_limit(kHeaderLimitBytes);
    stream_.expires_after(first ? kHeaderTimeout : kIdleTimeout);
    http::async_read_header(
        stream_, buffer_, *parser_,
        [self = shared_from_this()](beast::error_code error, std::size_t) {
          if (error) return self->failed(error);
          self->stream_.expires_after(kBodyTimeout);
          http::async_read(self->stream_, self->buffer_, *self->parser_,
                           [self](beast::error_code e, std::size_t) {
                             if (e) return self->failed(e);
                             const Request request = self->parser_->release();
                             self->write(answer(self->served_, self->guard_, request, self->peer_));
                           });
        });
  }

 private:
  // a request too large or malformed gets its 4xx; a client that went away or stalled, nothing
  void failed(beast::error_code error) {
    const auto refusal =
        read_failure_answer(error, guard_.max_body_bytes, kHeaderLimitBytes, kReadBufferBytes);
    if (!refusal) return;
    Response response{refusal->status, 11};
    response.set(http::field::content_type, "application/json");
    set_protective_headers(response);
    response.keep_alive(false);
    response.body() = json_text({{"error", refusal->message}});
    response.prepare_payload();
    write(std::move(response));
  }

  void write(Response response) {
    auto shared = std::make_shared<Response>(std::move(response));
    stream_.expires_after(kBodyTimeout);
    http::async_write(stream_, *shared,
                      [self = shared_from_this(), shared](beast::error_code e, std::size_t) {
                        if (!e && shared->keep_alive()) return self->read(false);
                        beast::error_code ignored;
                        self->stream_.socket().shutdown(tcp::socket::shutdown_send, ignored);
                      });
  }

  beast::tcp_stream stream_;
  Served& served_;
  Guard& guard_;
  ConnectionCounts::Slot slot_;
  std::string peer_;
  beast::flat_buffer buffer_{kReadBufferBytes};
  std::optional<http::request_parser<http::string_body>> parser_;
};

void accept(tcp::acceptor& acceptor, asio::steady_timer& backoff, Served& served, Guard& guard) {
  acceptor.async_accept([&](beast::error_code error, tcp::socket socket) {
    if (!error) {
      std::string peer = peer_address(socket);
      ConnectionCounts::Admission admission = guard.connections.admit(peer);
      if (admission.slot) {
        std::make_shared<Connection>(std::move(socket), served, guard, std::move(*admission.slot),
                                     std::move(peer))
            ->read();
      } else {
        std::make_shared<BusyConnection<beast::tcp_stream>>(beast::tcp_stream(std::move(socket)),
                                                            "policy-serve is " + admission.refusal)
            ->start();
      }
    }
    if (out_of_descriptors(error)) {
      backoff.expires_after(std::chrono::milliseconds(100));
      backoff.async_wait([&](beast::error_code) { accept(acceptor, backoff, served, guard); });
      return;
    }
    accept(acceptor, backoff, served, guard);
  });
}

}  // namespace

int run_policy_serve(int argc, char** argv) {
  if (argc < 3 || std::string(argv[2]).rfind("--", 0) == 0) {
    throw std::invalid_argument(
        "name a checkpoint: station policy-serve CKPT [--host H] [--port P] [--token-file F] "
        "[--allow-host NAME] [--max-connections N] [--max-connections-per-address N] [--no-token]");
  }
  const std::string checkpoint = argv[2];
  Args args(argc, argv, 3,
            {"host", "port", "token", "token-file", "allow-host", "max-connections",
             "max-connections-per-address", "max-body-mb"},
            {"no-token"});
  const std::string host = args.text("host", "127.0.0.1");
  boost::system::error_code error;
  const auto address = asio::ip::make_address(host, error);
  if (error) throw std::invalid_argument("--host: '" + host + "' is not an IP address");
  const std::string token = token_of(args, "policy-serve");
  if (args.on("no-token") && !token.empty()) {
    throw std::invalid_argument(
        "--no-token and --token (or --token-file, TRA_STATION_TOKEN): give one of them");
  }
  // off loopback anyone who reaches the port could drive with it: a token, or an explicit no
  if (!address.is_loopback() && token.empty() && !args.on("no-token")) {
    throw std::invalid_argument(
        "--host " + host +
        " is off loopback: give a token (--token-file PATH or "
        "TRA_STATION_TOKEN), or --no-token to serve anyone who can reach the port");
  }
  for (const std::string& name : args.texts("allow-host")) {
    if (!host_name_of(name) || name.find(':') != std::string::npos) {
      throw std::invalid_argument("--allow-host: '" + name + "' is not a host name");
    }
  }
  const int max_connections = static_cast<int>(args.integer("max-connections", 64, 1, 1 << 20));
  Guard guard{HostAllowList(host, args.texts("allow-host"), machine_host_name()), TokenGate(token),
              ConnectionCounts(max_connections, static_cast<int>(args.integer(
                                                    "max-connections-per-address",
                                                    std::min(max_connections, 16), 1, 1 << 20)))};
  if (args.has("max-body-mb")) {
    guard.max_body_bytes =
        static_cast<std::size_t>(1e6 * parse_real_flag("max-body-mb", args.text("max-body-mb"),
                                                       0.01, 4096, "megabytes in [0.01, 4096]"));
  }
  policy::set_torch_threads(1);
  Served served(checkpoint);
  asio::io_context io{1};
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
  if (!address.is_loopback() && token.empty()) {
    std::fprintf(stderr,
                 "policy-serve: warning: listening on %s without a token (--no-token): anyone "
                 "who can reach the port may drive with this policy\n",
                 host.c_str());
  }
  const json info = served.info();
  std::printf(
      "policy-serve %s (%s, %s, scene %s) listening on http://%s:%u: POST /act, /reset, /query; "
      "GET /info%s\n",
      info["id"].get<std::string>().c_str(), info["method"].get<std::string>().c_str(),
      info["mode"].get<std::string>().c_str(), info["scene"].get<std::string>().c_str(),
      host.c_str(), acceptor.local_endpoint().port(), token.empty() ? "" : " (token required)");
  std::fflush(stdout);
  asio::steady_timer backoff(io);
  accept(acceptor, backoff, served, guard);
  // a handler that throws loses its own connection, never the server
  for (;;) {
    try {
      io.run();
      return 0;
    } catch (const std::exception& e) {
      std::fprintf(stderr, "policy-serve: a handler failed (%s); serving on\n", e.what());
    }
  }
}

}  // namespace tra::station
