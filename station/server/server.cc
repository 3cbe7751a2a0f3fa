// The station's transport: the listener and its accept loop, HTTP connections (plain and TLS)
// with their guards, the WebSocket viewers and their broadcast; it routes /api to the resources.

#include "server/server.h"

#include <array>
#include <atomic>
#include <cstdio>
#include <deque>
#include <map>
#include <optional>
#include <type_traits>
#include <utility>

#include <boost/asio.hpp>
#include <boost/asio/ssl.hpp>
#include <boost/beast.hpp>
#include <boost/beast/ssl.hpp>
#include <boost/beast/websocket.hpp>
#include <boost/beast/websocket/ssl.hpp>

#include "base/clock.h"
#include "base/utf8.h"
#include "live/live_view.h"
#include "live/ws_command.h"
#include "net/busy_connection.h"
#include "net/connection_limits.h"
#include "net/http_target.h"
#include "net/request_guard.h"
#include "server/resources.h"
#include "sim/base/error.h"

namespace tra::station {

namespace asio = boost::asio;
namespace beast = boost::beast;
namespace http = beast::http;
namespace websocket = beast::websocket;
namespace fs = std::filesystem;
using tcp = asio::ip::tcp;
using nlohmann::json;
using TlsStream = beast::ssl_stream<beast::tcp_stream>;

// what the transport and the resources both answer with (resources.h)

Response json_response(const Request& request, http::status status, const json& body) {
  Response response{status, request.version()};
  response.set(http::field::content_type, "application/json");
  response.set(http::field::cache_control, "no-store");
  response.keep_alive(request.keep_alive());
  response.body() = json_text(body);
  response.prepare_payload();
  return response;
}

void require_get(const Request& request) {
  if (request.method() != http::verb::get) {
    fail(http::status::method_not_allowed, "use GET for " + shown(request.target()));
  }
}

namespace {

// The JSON error answer to `request` for the exception being handled (call it in a catch): an
// HttpError's status and message, 400 for bad scene or task input, 500 for anything else.
Response failure_response(const Request& request) {
  try {
    throw;
  } catch (const HttpError& e) {
    return json_response(request, e.status, {{"error", e.message}});
  } catch (const sim::InputError& e) {
    return json_response(request, http::status::bad_request, {{"error", e.what()}});
  } catch (const std::exception& e) {
    return json_response(request, http::status::internal_server_error, {{"error", e.what()}});
  } catch (...) {
    return json_response(request, http::status::internal_server_error,
                         {{"error", "the request failed with an unknown exception"}});
  }
}

// a JSON event as a viewer's queue holds it
std::shared_ptr<const std::string> event_text(const json& event) {
  return std::make_shared<const std::string>(json_text(event));
}

// one WebSocket client, over TCP or TLS (WsViewer)
class Viewer {
 public:
  explicit Viewer(int id) : id_(id) {}
  virtual ~Viewer() = default;
  int id() const { return id_; }
  bool authorized = false;
  std::string name;
  std::string address;  ///< the remote address ("local" for a viewer inside the process)

  virtual void queue_text(std::shared_ptr<const std::string> text) = 0;
  /// Queues a frame in its camera's slot, replacing an unsent one.
  virtual void queue_frame(std::size_t slot, std::shared_ptr<const std::string> frame) = 0;
  virtual void close() = 0;

 private:
  int id_;
};

// A viewer inside the process (Server::join_local_viewer): events go to a callback, frames nowhere.
class LocalViewer final : public Viewer {
 public:
  LocalViewer(int id, std::function<void(std::shared_ptr<const std::string>)> on_text)
      : Viewer(id), on_text_(std::move(on_text)) {}
  void queue_text(std::shared_ptr<const std::string> text) override { on_text_(std::move(text)); }
  void queue_frame(std::size_t, std::shared_ptr<const std::string>) override {}
  void close() override {}

 private:
  std::function<void(std::shared_ptr<const std::string>)> on_text_;
};

using ConnectionSlot = ConnectionCounts::Slot;

// a client message this many times the limit closes its connection (status 1009)
constexpr std::size_t kHardLimitFactor = 16;
// a request's line and headers together; a client's bytes waiting to be parsed (a header, a
// chunk's size line with its extensions) may fill twice that, so that no line grows without end
constexpr std::size_t kHeaderLimitBytes = 16 * 1024;
constexpr std::size_t kReadBufferBytes = 2 * kHeaderLimitBytes;

}  // namespace

struct Server::Impl {
  ServerOptions options;
  ServerServices services;
  HostAllowList hosts;
  std::optional<asio::ssl::context> tls;  // with --tls-cert and --tls-key
  // before the io_context: the handlers it destroys when it goes release their slots here
  ConnectionCounts connections{options.max_connections, options.max_connections_per_address};
  TokenGate token_gate{options.token};
  asio::io_context io{1};
  // API requests run here so the network thread never waits; two, so that one slow request
  // (a locked index) does not hold up the rest
  asio::thread_pool workers{2};
  tcp::acceptor acceptor{io};
  asio::steady_timer accept_backoff{io};
  std::atomic<int> viewers{0};
  std::map<int, std::weak_ptr<Viewer>> live;  // network thread only
  std::atomic<int> next_viewer{1};
  std::map<int, std::shared_ptr<LocalViewer>> local_viewers;
  int control_holder = 0;  // 0: nobody
  // what the REST resources read of the members above, and their scene catalogue
  ApiContext api{options, services, token_gate, connections, viewers};

  Impl(ServerOptions o, ServerServices s)
      : options(std::move(o)),
        services(std::move(s)),
        hosts(options.host, options.allowed_hosts, machine_host_name()) {}

  // why a request is refused before it is handled (403); nullopt when it may go on
  std::optional<std::string> refusal(const Request& request) const {
    return request_refusal(request, hosts, scheme());
  }
  std::string_view scheme() const { return tls ? "https" : "http"; }

  void accept();
  void on_viewer_joined(const std::shared_ptr<Viewer>& viewer);
  void on_viewer_left(int id);
  void broadcast_control();
  void handle_command(const std::shared_ptr<Viewer>& viewer, const std::string& text);
  void deliver(int viewer, std::shared_ptr<const std::string> json_text);

  // returns the response, or nullopt for an API request that a worker must answer
  std::optional<Response> handle_http(const Request& request);
  Response handle_api(const Request& request, const Target& target, const std::string& peer);
};

// throws HttpError 403 (no or a wrong token) or 429 (too many wrong ones from `peer`) unless
// the request carries the token as `Authorization: Bearer TOKEN`
void ApiContext::require_token(const Request& request, const std::string& peer,
                               const std::string& what) {
  using Kind = TokenGate::Verdict::Kind;
  const TokenGate::Verdict verdict =
      token_gate.check_bearer(peer, request[http::field::authorization]);
  if (verdict.kind == Kind::kBackedOff) {
    fail(http::status::too_many_requests, TokenGate::refusal_message(verdict, peer));
  }
  if (verdict.kind != Kind::kRight) {
    fail(http::status::forbidden, what + " needs the station's token (Authorization: Bearer T)" +
                                      (verdict.kind == Kind::kWrong ? ": wrong token" : ""));
  }
}

namespace {

template <class NextLayer>
class WsViewer final : public Viewer, public std::enable_shared_from_this<WsViewer<NextLayer>> {
 public:
  WsViewer(NextLayer next, Server::Impl& server, int id, ConnectionSlot slot, std::string peer)
      : Viewer(id), ws_(std::move(next)), server_(server), slot_(std::move(slot)) {
    address = std::move(peer);
  }

  void start(Request request) {
    upgrade_request_ = std::move(request);
    // messages over the limit get an error event; only absurd ones close the connection
    ws_.read_message_max(kHardLimitFactor * server_.options.max_message_bytes);
    // Beast pings a peer that has been silent for half the idle time and drops it at the whole
    auto timeout = websocket::stream_base::timeout::suggested(beast::role_type::server);
    timeout.idle_timeout = server_.options.websocket_timeout;
    timeout.keep_alive_pings = true;
    ws_.set_option(timeout);
    ws_.async_accept(upgrade_request_, [self = this->shared_from_this()](beast::error_code error) {
      if (error) return;
      self->server_.on_viewer_joined(self);
      self->read();
    });
  }

  void queue_text(std::shared_ptr<const std::string> text) override {
    // events are small; a client that lets hundreds pile up loses the oldest
    if (texts_.size() >= 256) texts_.pop_front();
    texts_.push_back(std::move(text));
    write();
  }

  void queue_frame(std::size_t slot, std::shared_ptr<const std::string> frame) override {
    frames_.at(slot) = std::move(frame);  // the newest replaces an unsent one
    write();
  }

  void close() override {
    beast::error_code ignored;
    beast::get_lowest_layer(ws_).socket().close(ignored);
  }

 private:
  void read() {
    ws_.async_read(buffer_, [self = this->shared_from_this()](beast::error_code error, std::size_t) {
      if (error) {  // closed, or a message so large that Beast closed with 1009
        self->server_.on_viewer_left(self->id());
        return;
      }
      const std::size_t size = self->buffer_.size();
      const std::string text = beast::buffers_to_string(self->buffer_.data());
      self->buffer_.consume(size);
      if (size > self->server_.options.max_message_bytes) {
        self->queue_text(event_text(
            json{{"type", "error"},
                 {"message", "message of " + std::to_string(size) + " bytes is larger than " +
                                 std::to_string(self->server_.options.max_message_bytes) +
                                 " bytes; ignored"},
                 {"command", nullptr}}));
      } else if (self->ws_.got_text()) {
        self->server_.handle_command(self, text);
      } else {
        self->queue_text(event_text(json{{"type", "error"},
                                         {"message", "commands are JSON text messages, not binary"},
                                         {"command", nullptr}}));
      }
      self->read();
    });
  }

  void write() {
    if (writing_) return;
    std::shared_ptr<const std::string> next;
    bool binary = false;
    if (!texts_.empty()) {
      next = std::move(texts_.front());
      texts_.pop_front();
    } else {
      for (std::size_t i = 0; i < frames_.size() && !next; ++i) {
        const std::size_t slot = (next_slot_ + i) % frames_.size();
        if (frames_[slot]) {
          next = std::move(frames_[slot]);
          frames_[slot].reset();
          next_slot_ = slot + 1;
          binary = true;
        }
      }
    }
    if (!next) return;
    writing_ = true;
    ws_.binary(binary);
    ws_.async_write(asio::buffer(*next), [self = this->shared_from_this(), next](
                                             beast::error_code error, std::size_t) {
      self->writing_ = false;
      if (error) return;  // the read side notices the closed connection
      self->write();
    });
  }

  websocket::stream<NextLayer> ws_;
  Request upgrade_request_;
  Server::Impl& server_;
  ConnectionSlot slot_;
  beast::flat_buffer buffer_;
  std::deque<std::shared_ptr<const std::string>> texts_;
  std::array<std::shared_ptr<const std::string>, kLiveCameras.size()> frames_;
  std::size_t next_slot_ = 0;
  bool writing_ = false;
};

template <class Stream>
constexpr bool kIsTls = std::is_same_v<Stream, TlsStream>;

// one HTTP connection, over TCP or TLS: requests in, responses out, until it upgrades to a
// WebSocket or closes
template <class Stream>
class HttpConnection final : public std::enable_shared_from_this<HttpConnection<Stream>> {
 public:
  HttpConnection(Stream stream, Server::Impl& server, ConnectionSlot slot, std::string peer)
      : stream_(std::move(stream)),
        server_(server),
        slot_(std::move(slot)),
        peer_(std::move(peer)) {}

  // the first request of a connection (after the TLS handshake): its headers are due within
  // the header time-out of the connection's opening
  void start() {
    if constexpr (kIsTls<Stream>) {
      beast::get_lowest_layer(stream_).expires_after(server_.options.header_timeout);
      stream_.async_handshake(asio::ssl::stream_base::server,
                              [self = this->shared_from_this()](beast::error_code error) {
                                if (error) return self->close();
                                self->read_header();
                              });
    } else {
      read_header();
    }
  }

 private:
  // a kept-alive connection: the next request may be idle for a while, then its headers are due
  void read_next() {
    if (buffer_.size() > 0) return read_header();  // pipelined: it has begun already
    beast::get_lowest_layer(stream_).expires_after(server_.options.idle_timeout);
    stream_.async_read_some(buffer_.prepare(4096), [self = this->shared_from_this()](
                                                       beast::error_code error, std::size_t n) {
      if (error) return self->shutdown();
      self->buffer_.commit(n);
      self->read_header();
    });
  }

  void read_header() {
    parser_.emplace();
    parser_->body_limit(server_.options.max_message_bytes);
    parser_->header_limit(kHeaderLimitBytes);
    beast::get_lowest_layer(stream_).expires_after(server_.options.header_timeout);
    http::async_read_header(stream_, buffer_, *parser_,
                            [self = this->shared_from_this()](beast::error_code error, std::size_t) {
                              if (error) return self->on_read(error);
                              beast::get_lowest_layer(self->stream_)
                                  .expires_after(self->server_.options.body_timeout);
                              http::async_read(self->stream_, self->buffer_, *self->parser_,
                                               [self](beast::error_code e, std::size_t) {
                                                 self->on_read(e);
                                               });
                            });
  }

 private:
  void on_read(beast::error_code error) {
    if (error == http::error::end_of_stream) return shutdown();
    if (error) {
      const auto answer = read_failure_answer(error, server_.options.max_message_bytes,
                                              kHeaderLimitBytes, kReadBufferBytes);
      if (!answer) return shutdown();
      buffer_.clear();  // what is left of a malformed or oversized request is not read
      Request request;
      return reply(json_response(request, answer->status, {{"error", answer->message}}), true);
    }
    Request request = parser_->release();
    if (const auto why = server_.refusal(request)) {
      return reply(json_response(request, http::status::forbidden, {{"error", *why}}), true);
    }
    if (websocket::is_upgrade(request)) return upgrade(std::move(request));
    std::optional<Response> response;
    try {
      response = server_.handle_http(request);
      if (!response) return defer(std::move(request));
    } catch (...) {
      response = failure_response(request);
    }
    reply(std::move(*response), !request.keep_alive());
  }

  // slow requests: computed on a worker, answered back on the network thread
  void defer(Request request) {
    asio::post(server_.workers, [self = this->shared_from_this(), request = std::move(request)]() {
      Response response;
      try {
        const Target target = parse_target(request.target());
        response = self->server_.handle_api(request, target, self->peer_);
      } catch (...) {
        response = failure_response(request);
      }
      asio::post(self->stream_.get_executor(),
                 [self, response = std::move(response), close = !request.keep_alive()]() mutable {
                   self->reply(std::move(response), close);
                 });
    });
  }

  void upgrade(Request request) {
    if (request.target() != "/ws") {
      return reply(
          json_response(request, http::status::not_found,
                        {{"error", "the WebSocket is at /ws, not " + shown(request.target())}}),
          true);
    }
    beast::get_lowest_layer(stream_).expires_never();
    auto viewer = std::make_shared<WsViewer<Stream>>(
        std::move(stream_), server_, server_.next_viewer++, std::move(slot_), peer_);
    viewer->start(std::move(request));
  }

  void reply(Response response, bool close) {
    set_protective_headers(response);
    if (close) response.keep_alive(false);  // says Connection: close, as it will
    auto shared = std::make_shared<Response>(std::move(response));
    http::async_write(stream_, *shared,
                      [self = this->shared_from_this(), shared, close](beast::error_code error, std::size_t) {
                        if (error || close) return self->shutdown();
                        self->read_next();
                      });
  }

  void shutdown() {
    if constexpr (kIsTls<Stream>) {
      beast::get_lowest_layer(stream_).expires_after(std::chrono::seconds(2));
      stream_.async_shutdown([self = this->shared_from_this()](beast::error_code) { self->close(); });
    } else {
      beast::error_code ignored;
      stream_.socket().shutdown(tcp::socket::shutdown_send, ignored);
    }
  }

  void close() {
    beast::error_code ignored;
    beast::get_lowest_layer(stream_).socket().close(ignored);
  }

  Stream stream_;
  Server::Impl& server_;
  ConnectionSlot slot_;
  std::string peer_;
  beast::flat_buffer buffer_{kReadBufferBytes};
  std::optional<http::request_parser<http::string_body>> parser_;
};

// a new connection's handler: requests, or past the connection limit the 503
template <class Stream>
void open_connection(Stream stream, Server::Impl& server) {
  std::string peer = peer_address(beast::get_lowest_layer(stream).socket());
  ConnectionCounts::Admission admission = server.connections.admit(peer);
  if (!admission.slot) {
    std::make_shared<BusyConnection<Stream>>(std::move(stream),
                                             "the station is " + admission.refusal)
        ->start();
  } else {
    std::make_shared<HttpConnection<Stream>>(std::move(stream), server, std::move(*admission.slot),
                                             std::move(peer))
        ->start();
  }
}

}  // namespace

void Server::Impl::accept() {
  acceptor.async_accept(asio::make_strand(io), [this](beast::error_code error, tcp::socket socket) {
    if (!error && tls) {
      open_connection(TlsStream(std::move(socket), *tls), *this);
    } else if (!error) {
      open_connection(beast::tcp_stream(std::move(socket)), *this);
    }
    if (!acceptor.is_open()) return;
    if (out_of_descriptors(error)) {
      accept_backoff.expires_after(std::chrono::milliseconds(100));
      accept_backoff.async_wait([this](beast::error_code) {
        if (acceptor.is_open()) accept();
      });
      return;
    }
    accept();
  });
}

void Server::Impl::on_viewer_joined(const std::shared_ptr<Viewer>& viewer) {
  live[viewer->id()] = viewer;
  viewers = static_cast<int>(live.size() - local_viewers.size());
  viewer->authorized = options.token.empty();
  json welcome = services.describe();
  welcome["type"] = "welcome";
  welcome["viewer"] = viewer->id();
  welcome["token_required"] = !options.token.empty();
  viewer->queue_text(event_text(welcome));
  viewer->queue_text(
      event_text(json{{"type", "control"},
                      {"holder", control_holder ? json(control_holder) : json(nullptr)},
                      {"you", control_holder == viewer->id()}}));
}

void Server::Impl::on_viewer_left(int id) {
  if (const auto it = live.find(id); it != live.end()) {
    if (auto viewer = it->second.lock()) viewer->close();
    live.erase(it);
  }
  local_viewers.erase(id);
  viewers = static_cast<int>(live.size() - local_viewers.size());
  if (control_holder == id) {
    control_holder = 0;
    broadcast_control();
  }
}

void Server::Impl::broadcast_control() {
  for (const auto& [id, weak] : live) {
    if (auto viewer = weak.lock()) {
      viewer->queue_text(
          event_text(json{{"type", "control"},
                          {"holder", control_holder ? json(control_holder) : json(nullptr)},
                          {"you", control_holder == id}}));
    }
  }
}

void Server::Impl::deliver(int viewer, std::shared_ptr<const std::string> text) {
  if (viewer == 0) {
    for (const auto& [id, weak] : live) {
      if (auto v = weak.lock()) v->queue_text(text);
    }
  } else if (const auto it = live.find(viewer); it != live.end()) {
    if (auto v = it->second.lock()) v->queue_text(std::move(text));
  }
}

void Server::Impl::handle_command(const std::shared_ptr<Viewer>& viewer, const std::string& text) {
  const auto error = [&](const std::string& message, const json& command) {
    viewer->queue_text(
        event_text(json{{"type", "error"}, {"message", message}, {"command", command}}));
  };
  CommandCheck check = check_command(text);
  if (check.kind == CommandCheck::Kind::kInvalid) return error(check.error, nullptr);
  if (check.kind == CommandCheck::Kind::kUnknown) return error(check.error, check.type);
  json& message = check.message;
  const std::string& type = check.type;
  if (check.kind == CommandCheck::Kind::kPing) {
    viewer->queue_text(event_text(json{{"type", "pong"},
                                       {"t", message.value("t", json(nullptr))},
                                       {"server_ms", wall_clock_ms()}}));
    return;
  }
  if (check.kind == CommandCheck::Kind::kHello) {
    if (message.contains("name") && message["name"].is_string()) {
      viewer->name = utf8_excerpt(message["name"].get<std::string>(), 64);
    }
    if (token_gate.required()) {
      const std::string presented = message.contains("token") && message["token"].is_string()
                                        ? message["token"].get<std::string>()
                                        : std::string();
      const TokenGate::Verdict verdict = token_gate.check(viewer->address, presented);
      viewer->authorized = verdict.kind == TokenGate::Verdict::Kind::kRight;
      if (verdict.kind == TokenGate::Verdict::Kind::kBackedOff) {
        return error(TokenGate::refusal_message(verdict, viewer->address), type);
      }
      if (!viewer->authorized)
        return error("wrong token: this viewer may watch but not control", type);
    }
    return;
  }
  if (type == "release_control") {
    if (control_holder == viewer->id()) {
      control_holder = 0;
      broadcast_control();
    }
    return;
  }
  if (!viewer->authorized) {
    return error("this station needs a token to control it: send {\"type\": \"hello\", "
                 "\"token\": ...}",
                 type);
  }
  if (control_holder != 0 && control_holder != viewer->id()) {
    return error("viewer " + std::to_string(control_holder) + " holds the control lock", type);
  }
  if (control_holder == 0) {
    control_holder = viewer->id();
    broadcast_control();
  }
  if (type == "take_control") return;
  if (!services.submit(SessionCommand{viewer->id(), std::move(message)})) {
    error("the station is busy: too many commands wait for the simulation; this one was dropped",
          type);
  }
}

std::optional<Response> Server::Impl::handle_http(const Request& request) {
  const Target target = parse_target(request.target());
  // the API reads the store, episode files and scenes, any of which can be slow (a locked
  // index, a cold disk): a worker answers it, so the network thread never waits
  if (!target.segments.empty() && target.segments[0] == "api") return std::nullopt;
  return static_file_response(request, target, options.web_dir);
}

// docs/api.md's REST endpoints, each to its resource (resources.h)
Response Server::Impl::handle_api(const Request& request, const Target& target,
                                  const std::string& peer) {
  const auto& s = target.segments;
  if (s.size() == 2 && s[1] == "health") return health_response(api, request);
  if (s.size() == 2 && s[1] == "scenes") return scenes_response(api, request);
  if (s.size() == 2 && s[1] == "tasks") return tasks_response(api, request, target);
  if (s.size() == 2 && s[1] == "goals") return goals_response(api, request, target);
  if (s.size() == 4 && s[1] == "goals") return goal_image_response(api, request, target);
  if (s.size() >= 2 && s[1] == "suites") return suites_response(api, request, target);
  if (s.size() == 2 && s[1] == "episodes") return episodes_response(api, request, target);
  if (s.size() >= 3 && s[1] == "episodes") return episode_response(api, request, target, peer);
  if (s.size() == 2 && s[1] == "policies") return policies_response(api, request);
  if (s.size() == 3 && s[1] == "policies" && s[2] == "test") return policy_test_response(api, request, peer);
  if (s.size() == 4 && s[1] == "policies" && s[3] == "metrics") {
    return policy_metrics_response(api, request, target);
  }
  if (s.size() == 2 && s[1] == "stats") return stats_response(api, request);
  if (s.size() >= 2 && s.size() <= 4 && s[1] == "jobs") return jobs_response(api, request, target, peer);
  if (s.size() >= 2 && s.size() <= 5 && s[1] == "arena") return arena_response(api, request, target, peer);
  if (s.size() == 2 && s[1] == "leaderboard") return leaderboard_response(api, request, target);
  fail(http::status::not_found, "no API endpoint " + quoted_text(request.target()));
}

Server::Server(ServerOptions options, ServerServices services)
    : impl_(std::make_unique<Impl>(std::move(options), std::move(services))) {
  const ServerOptions& o = impl_->options;
  if (o.tls_cert.empty() != o.tls_key.empty()) {
    throw std::invalid_argument("--tls-cert and --tls-key: give both or neither");
  }
  if (!o.tls_cert.empty()) {
    impl_->tls.emplace(asio::ssl::context::tls_server);
    impl_->tls->set_options(asio::ssl::context::default_workarounds | asio::ssl::context::no_sslv2 |
                            asio::ssl::context::no_sslv3 | asio::ssl::context::no_tlsv1 |
                            asio::ssl::context::no_tlsv1_1);
    auto load = [](const fs::path& file, const char* what, auto&& use) {
      beast::error_code e;
      use(e);
      if (e) {
        throw std::invalid_argument(std::string(what) + " '" + file.string() +
                                    "': " + e.message() + " (expected a PEM file)");
      }
    };
    load(o.tls_cert, "--tls-cert", [&](beast::error_code& e) {
      impl_->tls->use_certificate_chain_file(o.tls_cert.string(), e);
    });
    load(o.tls_key, "--tls-key", [&](beast::error_code& e) {
      impl_->tls->use_private_key_file(o.tls_key.string(), asio::ssl::context::pem, e);
    });
  }
  beast::error_code error;
  const auto address = asio::ip::make_address(impl_->options.host, error);
  if (error) throw std::runtime_error("--host: invalid address '" + impl_->options.host + "'");
  const tcp::endpoint endpoint(address, impl_->options.port);
  const std::string where = impl_->options.host + ":" + std::to_string(impl_->options.port);
  impl_->acceptor.open(endpoint.protocol(), error);
  if (!error) impl_->acceptor.set_option(asio::socket_base::reuse_address(true), error);
  if (!error) impl_->acceptor.bind(endpoint, error);
  if (!error) impl_->acceptor.listen(asio::socket_base::max_listen_connections, error);
  if (error) throw std::runtime_error("cannot listen on " + where + ": " + error.message());
  impl_->accept();
}

Server::~Server() {
  stop();
  impl_->workers.join();
}

std::uint16_t Server::port() const { return impl_->acceptor.local_endpoint().port(); }

std::string Server::scheme() const { return std::string(impl_->scheme()); }

void Server::run(bool handle_signals) {
  std::optional<asio::signal_set> signals;
  if (handle_signals) {
    signals.emplace(impl_->io, SIGINT, SIGTERM);
    signals->async_wait([this](beast::error_code, int) { stop(); });
  }
  // a handler that throws loses its own connection, never the station: the loop serves on
  for (;;) {
    try {
      impl_->io.run();
      return;
    } catch (const std::exception& e) {
      std::fprintf(stderr, "station: a network handler failed (%s); serving on\n", e.what());
    } catch (...) {
      std::fprintf(stderr, "station: a network handler failed; serving on\n");
    }
  }
}

void Server::stop() {
  asio::post(impl_->io, [this] {
    beast::error_code ignored;
    impl_->acceptor.close(ignored);
    for (const auto& [id, weak] : impl_->live) {
      if (auto viewer = weak.lock()) viewer->close();
    }
    impl_->io.stop();
  });
}

void Server::broadcast_frame(std::size_t slot, std::shared_ptr<const std::string> message) {
  asio::post(impl_->io, [this, slot, message = std::move(message)] {
    for (const auto& [id, weak] : impl_->live) {
      if (auto viewer = weak.lock()) viewer->queue_frame(slot, message);
    }
  });
}

void Server::send_event(int viewer, std::string text) {
  asio::post(impl_->io, [this, viewer, text = std::make_shared<const std::string>(std::move(text))] {
    impl_->deliver(viewer, text);
  });
}

int Server::viewer_count() const { return impl_->viewers.load(); }

int Server::join_local_viewer(std::string name,
                              std::function<void(std::shared_ptr<const std::string>)> on_text) {
  const int id = impl_->next_viewer++;
  asio::post(impl_->io, [this, id, name = std::move(name), on_text = std::move(on_text)]() mutable {
    auto viewer = std::make_shared<LocalViewer>(id, std::move(on_text));
    viewer->name = std::move(name);
    viewer->address = "local";
    impl_->local_viewers[id] = viewer;
    impl_->on_viewer_joined(viewer);
    viewer->authorized = true;
  });
  return id;
}

void Server::local_command(int viewer, std::string text) {
  asio::post(impl_->io, [this, viewer, text = std::move(text)] {
    if (const auto it = impl_->local_viewers.find(viewer); it != impl_->local_viewers.end()) {
      impl_->handle_command(it->second, text);
    }
  });
}

void Server::leave_local_viewer(int viewer) {
  asio::post(impl_->io, [this, viewer] { impl_->on_viewer_left(viewer); });
}

}  // namespace tra::station
