// `station policy-serve CKPT [--protocol http|openpi] [--host H] [--port P]`: a trained checkpoint
// behind the remote policy protocols (docs/api.md, "Remote policies"), so that a station, a Python
// script or another robot can drive with it: over HTTP, OpenVLA's POST /act, Octo-style POST
// /reset + POST /query, GET /info; or over openpi's WebSocket (msgpack observations and actions,
// GET /healthz).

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
#include <boost/beast/websocket.hpp>
#include <nlohmann/json.hpp>

#include "base/args.h"
#include "base/utf8.h"
#include "net/busy_connection.h"
#include "net/connection_limits.h"
#include "net/http_target.h"
#include "net/request_guard.h"
#include "policies/openpi_protocol.h"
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
namespace websocket = beast::websocket;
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

  // what both protocols say of the checkpoint
  json checkpoint_facts() const {
    return {{"method", policy::to_string(info_.config.method)},
            {"mode", policy::to_string(info_.config.mode)},
            {"scene", info_.scene},
            {"frame_size", info_.frame_size},
            {"object_state_size", object_state_size_},
            {"language", policy::takes_language(info_.config.method)},
            {"goals", policy::takes_goals(info_.config.method)}};
  }

  json info() const {
    json j = checkpoint_facts();
    j["id"] = info_.id;
    j["sessions"] = true;
    j["max_sessions"] = kMaxSessions;
    j["endpoints"] = {"POST /act", "POST /reset", "POST /query", "GET /info"};
    return j;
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
      if (info_.config.mode == policy::ObservationMode::kPixels) {
        const sim::Image image = image_field(goal);
        condition_on_goal(s, proprio_field(goal), {}, &image);
      } else {
        condition_on_goal(s, proprio_field(goal), numbers_field(goal, "object_state"), nullptr);
      }
    } else {
      throw BadRequest("/reset takes {\"instruction\": TEXT} or {\"goal\": OBSERVATION}");
    }
    return {{"ok", true}, {"conditioning", s.policy->conditioning()}};
  }

  json query(const json& body) { return {{"action", action_json(action(session(body), body))}}; }

  // What an openpi client is told first: the checkpoint, and the keys it reads.
  json openpi_metadata() const {
    const bool pixels = info_.config.mode == policy::ObservationMode::kPixels;
    json j = checkpoint_facts();
    j["protocol"] = "openpi";
    j["name"] = info_.id;
    j["action_dim"] = 7;
    j["sessions"] = false;
    j["reads"] = {"observation/state", pixels ? "observation/image" : "observation/object_state", "prompt",
                  pixels ? "goal/image" : "goal/object_state", "goal/state"};
    return j;
  }

  // An openpi observation of session `id` (one per connection): the session conditioned on what
  // it carries when that differs from the last, then its action.
  sim::Action openpi_act(const std::string& id, const openpi::Observation& o) {
    const bool pixels = info_.config.mode == policy::ObservationMode::kPixels;
    const std::string reads =
        pixels ? "a pixels checkpoint reads it, at " + std::to_string(info_.frame_size) + " a side"
               : "a state checkpoint reads it, " + std::to_string(object_state_size_) + " values";
    if (pixels && !o.image) throw BadRequest("'observation/image' is missing (" + reads + ")");
    if (!pixels && !o.object_state)
      throw BadRequest("'observation/object_state' is missing (" + reads + ")");
    Session& s = session_named(id);
    const std::string key = openpi::conditioning_key(o);
    if (key != s.openpi_conditioning || s.policy->conditioning().empty()) {
      if (o.goal_state) {
        if (pixels && !o.goal_image) throw BadRequest("'goal/image' is missing (" + reads + ")");
        if (!pixels && !o.goal_object_state)
          throw BadRequest("'goal/object_state' is missing (" + reads + ")");
        condition_on_goal(s, proprio_of(*o.goal_state),
                          o.goal_object_state.value_or(std::vector<double>{}),
                          o.goal_image ? &*o.goal_image : nullptr);
      } else {
        condition(s, o.prompt);
      }
      s.openpi_conditioning = key;
    }
    return act_on(s, proprio_of(o.state), pixels ? std::vector<double>{} : *o.object_state,
                  pixels ? &*o.image : nullptr);
  }

  // a session no client will name again (an openpi connection that closed)
  void forget(const std::string& id) { sessions_.erase(id); }

 private:
  struct Session {
    std::unique_ptr<policy::Policy> policy;
    std::string instruction;  // what an /act client last conditioned it on
    std::uint64_t last_used = 0;
    std::string openpi_conditioning;  // openpi::conditioning_key of what it is conditioned on
  };

  // the request's session
  Session& session(const json& body) {
    std::string id;
    if (body.contains("session")) {
      if (!body["session"].is_string()) throw BadRequest("'session' must be a string");
      id = body["session"].get<std::string>();
      if (id.size() > 200) throw BadRequest("'session' is longer than 200 characters");
    }
    return session_named(id);
  }

  // the session `id`, loading a policy for a new one (and forgetting the least recently used
  // session beyond kMaxSessions)
  Session& session_named(const std::string& id) {
    auto found = sessions_.find(id);
    if (found == sessions_.end()) {
      if (sessions_.size() >= kMaxSessions) {
        sessions_.erase(std::min_element(sessions_.begin(), sessions_.end(), [](const auto& a, const auto& b) {
          return a.second.last_used < b.second.last_used;
        }));
      }
      found = sessions_.emplace(id, Session{policy::Policy::load(checkpoint_), "", 0, ""}).first;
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

  // a goal of the checkpoint's mode: the image for pixels, else the object state
  void condition_on_goal(Session& s, const sim::Proprio& proprio,
                         const std::vector<double>& objects, const sim::Image* image) {
    try {
      if (info_.config.mode == policy::ObservationMode::kPixels) {
        s.policy->condition_on_goal_image(*image, proprio);
      } else {
        s.policy->condition_on_goal(proprio, objects);
      }
    } catch (const std::invalid_argument& e) {
      throw BadRequest(e.what());
    }
    s.instruction.clear();
  }

  sim::Action action(Session& s, const json& body) {
    if (s.policy->conditioning().empty()) {
      throw BadRequest("not conditioned yet: POST /reset with an instruction or a goal first");
    }
    const bool pixels = info_.config.mode == policy::ObservationMode::kPixels;
    std::optional<sim::Image> frame;
    if (pixels) frame = image_field(body);
    const std::vector<double> objects = pixels ? std::vector<double>{} : numbers_field(body, "object_state");
    return act_on(s, proprio_field(body), objects, frame ? &*frame : nullptr);
  }

  // the action of a conditioned session for an observation: the frame in pixels mode, else the
  // object state
  sim::Action act_on(Session& s, const sim::Proprio& proprio, const std::vector<double>& objects,
                     const sim::Image* frame) {
    if (s.policy->conditioning().empty()) throw BadRequest("not conditioned yet");
    try {
      return s.policy->act(proprio, objects, frame, limits_);
    } catch (const std::invalid_argument& e) {
      throw BadRequest(e.what());
    }
  }

  static sim::Proprio proprio_of(const std::array<double, 7>& values) {
    sim::Proprio p{};
    std::copy(values.begin(), values.end(), p.begin());
    return p;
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
  bool openpi = false;  // --protocol openpi: a WebSocket and GET /healthz
};

constexpr std::size_t kHeaderLimitBytes = 16 * 1024;
// a client's bytes waiting to be parsed, so that no line grows without end
constexpr std::size_t kReadBufferBytes = 2 * kHeaderLimitBytes;
constexpr auto kHeaderTimeout = std::chrono::seconds(10);
constexpr auto kBodyTimeout = std::chrono::seconds(30);
constexpr auto kIdleTimeout = std::chrono::seconds(60);

// an answer with a JSON body, as policy-serve makes every one
Response json_response(const Request& request, http::status status, const json& body) {
  Response response{status, request.version()};
  response.set(http::field::content_type, "application/json");
  response.set(http::field::cache_control, "no-store");
  set_protective_headers(response);
  response.keep_alive(request.keep_alive());
  response.body() = json_text(body);
  response.prepare_payload();
  return response;
}

// What the guards answer a request they refuse (403 a foreign Host or Origin or a cross-site
// write, 429 an address backed off, 401 no or a wrong token), or nullopt when it may go on. An
// openpi client's `Authorization: Api-Key T` (openpi_client's form) counts as `Bearer T`.
std::optional<Response> guard_refusal(Guard& guard, const Request& request,
                                      const std::string& peer) {
  if (const auto why = request_refusal(request, guard.hosts, "http")) {
    return json_response(request, http::status::forbidden, {{"error", *why}});
  }
  std::string authorization(request[http::field::authorization]);
  if (guard.openpi && authorization.rfind("Api-Key ", 0) == 0)
    authorization = "Bearer " + authorization.substr(8);
  using Kind = TokenGate::Verdict::Kind;
  const TokenGate::Verdict verdict = guard.token.check_bearer(peer, authorization);
  if (verdict.kind == Kind::kBackedOff) {
    return json_response(request, http::status::too_many_requests,
                         {{"error", TokenGate::refusal_message(verdict, peer)}});
  }
  if (verdict.kind != Kind::kRight) {
    Response response = json_response(
        request, http::status::unauthorized,
        {{"error", std::string("this policy server needs its token (Authorization: Bearer T") +
                       (guard.openpi ? " or Api-Key T" : "") + ")" +
                       (verdict.kind == Kind::kWrong ? ": wrong token" : "")}});
    response.set(http::field::www_authenticate, "Bearer");
    return response;
  }
  return std::nullopt;
}

Response answer(Served& served, Guard& guard, const Request& request, const std::string& peer) {
  const auto reply = [&](http::status status, const json& body) {
    return json_response(request, status, body);
  };
  const std::string target(request.target());
  try {
    if (auto refused = guard_refusal(guard, request, peer)) return std::move(*refused);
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

// What `--protocol openpi` answers a request that is not a WebSocket upgrade: GET /healthz "OK",
// as openpi's server does, even without the token (a health probe has none), else 426.
Response openpi_http_answer(Guard& guard, const Request& request, const std::string& peer) {
  const std::string target(request.target());
  if (target == "/healthz" && request.method() == http::verb::get) {
    if (const auto why = request_refusal(request, guard.hosts, "http")) {
      return json_response(request, http::status::forbidden, {{"error", *why}});
    }
    Response response{http::status::ok, request.version()};
    response.set(http::field::content_type, "text/plain");
    response.set(http::field::cache_control, "no-store");
    set_protective_headers(response);
    response.keep_alive(request.keep_alive());
    response.body() = "OK\n";
    response.prepare_payload();
    return response;
  }
  if (auto refused = guard_refusal(guard, request, peer)) return std::move(*refused);
  Response response =
      json_response(request, http::status::upgrade_required,
                    {{"error",
                      "this is an openpi policy server: open a WebSocket (msgpack observations and "
                      "actions) or GET /healthz"}});
  response.set(http::field::upgrade, "websocket");
  return response;
}

// One openpi client over a WebSocket: the metadata first, then an action for each observation
// (each frame a msgpack map), its session's policy its own; an observation it cannot act on is
// answered with a text frame saying why and close code 1011, as openpi's server does. Counted
// against the connection limits while it is open; its session goes with it.
class OpenpiConnection : public std::enable_shared_from_this<OpenpiConnection> {
 public:
  OpenpiConnection(beast::tcp_stream stream, Served& served, Guard& guard,
                   ConnectionCounts::Slot slot)
      : ws_(std::move(stream)), served_(served), guard_(guard), slot_(std::move(slot)) {
    static std::uint64_t opened = 0;  // the io thread's only
    session_ = "openpi-" + std::to_string(++opened);
  }
  ~OpenpiConnection() { served_.forget(session_); }

  void start(const Request& request) {
    beast::get_lowest_layer(ws_).expires_never();  // the WebSocket's own time-outs from here
    ws_.set_option(websocket::stream_base::timeout::suggested(beast::role_type::server));
    ws_.read_message_max(guard_.max_body_bytes);
    ws_.async_accept(request, [self = shared_from_this()](beast::error_code error) {
      if (error) return;
      self->send(openpi::pack(self->served_.openpi_metadata()));
    });
  }

 private:
  void send(std::string message) {
    auto shared = std::make_shared<std::string>(std::move(message));
    ws_.binary(true);
    ws_.async_write(asio::buffer(*shared),
                    [self = shared_from_this(), shared](beast::error_code error, std::size_t) {
                      if (!error) self->read();
                    });
  }

  void read() {
    buffer_.clear();
    ws_.async_read(buffer_, [self = shared_from_this()](beast::error_code error, std::size_t) {
      if (!error) self->answer();
    });
  }

  void answer() {
    std::string reply;
    try {
      if (!ws_.got_binary())
        throw BadRequest("an observation must be a binary frame of msgpack, not text");
      const openpi::Observation o =
          openpi::observation_of(openpi::unpack(beast::buffers_to_string(buffer_.data())));
      const auto started = std::chrono::steady_clock::now();
      const sim::Action action = served_.openpi_act(session_, o);
      const double infer_ms =
          std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - started)
              .count();
      reply = openpi::pack(openpi::action_message(action, infer_ms));
    } catch (const std::exception& e) {
      return fail(e.what());
    } catch (...) {
      return fail("the observation failed with an unknown exception");
    }
    send(std::move(reply));
  }

  // the error as a text frame, then close code 1011 (internal error), as openpi's server does
  void fail(const std::string& error) {
    auto text = std::make_shared<std::string>(valid_utf8(error));
    ws_.text(true);
    ws_.async_write(
        asio::buffer(*text), [self = shared_from_this(), text](beast::error_code e, std::size_t) {
          if (e) return;
          self->ws_.async_close(
              websocket::close_reason(websocket::close_code::internal_error,
                                      "policy-serve: the error is in the previous frame"),
              [self](beast::error_code) {});
        });
  }

  websocket::stream<beast::tcp_stream> ws_;
  Served& served_;
  Guard& guard_;
  ConnectionCounts::Slot slot_;
  std::string session_;
  beast::flat_buffer buffer_;
};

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
                             if (self->guard_.openpi) return self->openpi(request);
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

  // --protocol openpi: a guarded WebSocket upgrade becomes an OpenpiConnection, its slot with it
  void openpi(const Request& request) {
    if (!websocket::is_upgrade(request)) return write(openpi_http_answer(guard_, request, peer_));
    if (auto refused = guard_refusal(guard_, request, peer_)) {
      refused->keep_alive(false);
      return write(std::move(*refused));
    }
    std::make_shared<OpenpiConnection>(std::move(stream_), served_, guard_, std::move(slot_))
        ->start(request);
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
        "name a checkpoint: station policy-serve CKPT [--protocol http|openpi] [--host H] [--port "
        "P] "
        "[--token-file F] "
        "[--allow-host NAME] [--max-connections N] [--max-connections-per-address N] [--no-token]");
  }
  const std::string checkpoint = argv[2];
  Args args(argc, argv, 3,
            {"protocol", "host", "port", "token", "token-file", "allow-host", "max-connections",
             "max-connections-per-address", "max-body-mb"},
            {"no-token"});
  const std::string protocol = args.text("protocol", "http");
  if (protocol != "http" && protocol != "openpi") {
    throw std::invalid_argument("--protocol: expected http or openpi, got " +
                                quoted_text(protocol));
  }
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
  guard.openpi = protocol == "openpi";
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
  const unsigned port = acceptor.local_endpoint().port();
  const std::string endpoints = guard.openpi ? "openpi: a WebSocket at ws://" + host + ":" +
                                                   std::to_string(port) + " (msgpack), GET /healthz"
                                             : "POST /act, /reset, /query; GET /info";
  std::printf("policy-serve %s (%s, %s, scene %s) listening on http://%s:%u: %s%s\n",
              info["id"].get<std::string>().c_str(), info["method"].get<std::string>().c_str(),
              info["mode"].get<std::string>().c_str(), info["scene"].get<std::string>().c_str(),
              host.c_str(), port, endpoints.c_str(), token.empty() ? "" : " (token required)");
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
