#include "net/ws_client.h"

#include <algorithm>
#include <cctype>
#include <stdexcept>

#include <boost/asio.hpp>
#include <boost/beast.hpp>
#include <boost/beast/websocket.hpp>

namespace tra::station {

namespace asio = boost::asio;
namespace beast = boost::beast;
namespace http = beast::http;
namespace websocket = beast::websocket;
using tcp = asio::ip::tcp;

namespace {

// runs the io_context until `done` or the timeout, leaving what is pending as it is
bool run_for(asio::io_context& io, const bool& done, std::chrono::milliseconds timeout) {
  io.restart();
  const auto deadline = std::chrono::steady_clock::now() + timeout;
  while (!done && std::chrono::steady_clock::now() < deadline) {
    io.run_one_until(deadline);
  }
  return done;
}

enum class Wait { kDone, kTimedOut, kCancelled };

// runs the io_context until `done`, the deadline, or `cancelled` (polled every 20 ms) holds,
// leaving what is pending as it is
Wait run_polled(asio::io_context& io, const bool& done,
                std::chrono::steady_clock::time_point deadline,
                const std::atomic<bool>* cancelled) {
  io.restart();
  while (!done) {
    if (cancelled && cancelled->load()) return Wait::kCancelled;
    const auto now = std::chrono::steady_clock::now();
    if (now >= deadline) return Wait::kTimedOut;
    io.run_one_until(cancelled ? std::min(deadline, now + std::chrono::milliseconds(20))
                               : deadline);
  }
  return Wait::kDone;
}

}  // namespace

struct WsClient::Impl {
  asio::io_context io;
  websocket::stream<tcp::socket> ws{io};
  beast::flat_buffer buffer;
  bool closed = false;
  // A read outlives a read() call that timed out: cancelling a WebSocket read would leave the
  // stream unusable, so the next call waits on the same one.
  bool reading = false;
  bool read_done = false;
  beast::error_code read_error;
};

WsClient::WsClient(const std::string& host, std::uint16_t port, const std::string& path,
                   const std::string& origin)
    : WsClient(host, port, [&] {
        Options o;
        o.path = path;
        o.origin = origin;
        return o;
      }()) {}

WsClient::WsClient(const std::string& host, std::uint16_t port, const Options& options)
    : impl_(std::make_unique<Impl>()) {
  const std::string where = "ws://" + host + ":" + std::to_string(port) + options.path;
  const auto deadline = std::chrono::steady_clock::now() + options.timeout;
  Impl& c = *impl_;
  bool done = false;
  beast::error_code error;
  // runs the handlers until done; past the deadline or once cancelled, closes the socket, lets
  // the aborted handlers run (they hold references to this frame) and says why
  const auto wait = [&](const std::string& what) {
    const Wait ended = run_polled(c.io, done, deadline, options.cancelled);
    if (ended == Wait::kDone) return;
    beast::error_code ignored;
    c.ws.next_layer().close(ignored);
    c.io.restart();
    c.io.run_for(std::chrono::milliseconds(50));
    throw std::runtime_error(ended == Wait::kCancelled
                                 ? "interrupted (" + what + ")"
                                 : "no response within " + std::to_string(options.timeout.count()) +
                                       " ms (" + what + ")");
  };
  try {
    tcp::resolver resolver(c.io);
    const auto endpoints = resolver.resolve(host, std::to_string(port));
    asio::async_connect(c.ws.next_layer(), endpoints,
                        [&](beast::error_code e, const tcp::endpoint&) {
                          error = e;
                          done = true;
                        });
    wait("connecting");
    if (error) throw std::runtime_error(error.message());
    if (options.max_message_bytes > 0) c.ws.read_message_max(options.max_message_bytes);
    c.ws.set_option(websocket::stream_base::decorator(
        [origin = options.origin, headers = options.headers](websocket::request_type& r) {
          if (!origin.empty()) r.set(http::field::origin, origin);
          for (const auto& [name, value] : headers) r.set(name, value);
        }));
    websocket::response_type response;
    done = false;
    c.ws.async_handshake(response, host + ":" + std::to_string(port), options.path,
                         [&](beast::error_code e) {
                           error = e;
                           done = true;
                         });
    wait("the handshake");
    if (error) {
      throw std::runtime_error(error.message() + " (HTTP " +
                               std::to_string(response.result_int()) + ")");
    }
  } catch (const std::exception& e) {
    throw std::runtime_error("cannot open " + where + ": " + e.what());
  }
}

WsClient::~WsClient() {
  beast::error_code ignored;
  impl_->ws.next_layer().close(ignored);
}

void WsClient::send_text(const std::string& text) {
  send(text, false, std::chrono::seconds(30), nullptr);
}

void WsClient::send_binary(const std::string& data, std::chrono::milliseconds timeout,
                           const std::atomic<bool>* cancelled) {
  send(data, true, timeout, cancelled);
}

void WsClient::send(const std::string& data, bool binary, std::chrono::milliseconds timeout,
                    const std::atomic<bool>* cancelled) {
  // written asynchronously, beside a read that may be pending (and answering a ping)
  bool done = false;
  beast::error_code error;
  impl_->ws.binary(binary);
  impl_->ws.async_write(asio::buffer(data), [&](beast::error_code e, std::size_t) {
    error = e;
    done = true;
  });
  const Wait ended =
      run_polled(impl_->io, done, std::chrono::steady_clock::now() + timeout, cancelled);
  if (ended != Wait::kDone) {
    beast::error_code ignored;
    impl_->ws.next_layer().cancel(ignored);
    impl_->io.restart();
    impl_->io.run_for(std::chrono::milliseconds(200));
    impl_->closed = true;
    throw std::runtime_error(
        "WebSocket write of " + std::to_string(data.size()) + " bytes " +
        (ended == Wait::kCancelled
             ? std::string("interrupted")
             : "did not finish in " + std::to_string(timeout.count()) + " ms"));
  }
  if (error) throw beast::system_error(error);
}

std::optional<WsClient::Message> WsClient::read(std::chrono::milliseconds timeout) {
  Impl& c = *impl_;
  if (c.closed) return std::nullopt;
  if (!c.reading) {
    c.reading = true;
    c.read_done = false;
    c.buffer.clear();
    c.ws.async_read(c.buffer, [&c](beast::error_code e, std::size_t) {
      c.read_error = e;
      c.read_done = true;
    });
  }
  if (!run_for(c.io, c.read_done, timeout)) return std::nullopt;  // still open, still reading
  c.reading = false;
  if (c.read_error) {
    c.closed = true;
    return std::nullopt;
  }
  return Message{c.ws.got_binary(), beast::buffers_to_string(c.buffer.data())};
}

std::optional<nlohmann::json> WsClient::wait_event(const std::string& type,
                                                   std::chrono::milliseconds timeout) {
  const auto deadline = std::chrono::steady_clock::now() + timeout;
  for (;;) {
    const auto left = std::chrono::duration_cast<std::chrono::milliseconds>(
        deadline - std::chrono::steady_clock::now());
    if (left.count() <= 0) return std::nullopt;
    const auto message = read(left);
    if (!message) return std::nullopt;
    if (message->binary) continue;
    nlohmann::json event = nlohmann::json::parse(message->data, nullptr, false);
    if (event.is_object() && event.value("type", "") == type) return event;
  }
}

std::optional<nlohmann::json> WsClient::wait_event_until(
    const std::string& type, const std::function<bool(const nlohmann::json&)>& until,
    std::chrono::milliseconds timeout, nlohmann::json* last) {
  const auto deadline = std::chrono::steady_clock::now() + timeout;
  for (;;) {
    const auto left = std::chrono::duration_cast<std::chrono::milliseconds>(
        deadline - std::chrono::steady_clock::now());
    if (left.count() <= 0) return std::nullopt;
    auto event = wait_event(type, left);
    if (!event) return std::nullopt;
    if (last) *last = *event;
    if (until(*event)) return event;
  }
}

bool WsClient::closed() const { return impl_->closed; }
int WsClient::close_code() const { return impl_->closed ? impl_->ws.reason().code : 0; }
std::string WsClient::close_reason() const {
  if (!impl_->closed) return "";
  const auto& reason = impl_->ws.reason().reason;
  return std::string(reason.data(), reason.size());
}
std::string WsClient::close_error() const {
  return impl_->read_error ? impl_->read_error.message() : "";
}

FrameMessage parse_frame_message(const std::string& message) {
  if (message.size() < 4) throw std::invalid_argument("frame message shorter than its length prefix");
  std::uint32_t n = 0;
  for (int i = 0; i < 4; ++i) n |= static_cast<std::uint32_t>(static_cast<unsigned char>(message[i])) << (8 * i);
  if (4 + static_cast<std::size_t>(n) > message.size()) {
    throw std::invalid_argument("frame header length " + std::to_string(n) + " exceeds the message");
  }
  FrameMessage frame;
  frame.header = nlohmann::json::parse(message.substr(4, n), nullptr, false);
  if (!frame.header.is_object()) throw std::invalid_argument("frame header is not a JSON object");
  frame.jpeg = message.substr(4 + n);
  return frame;
}

HttpResult http_request(const std::string& host, std::uint16_t port, const std::string& target,
                        const std::string& method, const std::string& body,
                        const std::map<std::string, std::string>& headers,
                        std::chrono::milliseconds timeout, const std::atomic<bool>* cancelled,
                        std::size_t max_body_bytes) {
  const std::string where = "http://" + host + ":" + std::to_string(port);
  const auto deadline = std::chrono::steady_clock::now() + timeout;
  asio::io_context io;
  tcp::socket socket(io);
  bool done = false;
  beast::error_code error;
  // runs the exchange's handlers until it is done, the deadline passes or it is cancelled; in
  // the last two cases cancels what is pending and says why
  const auto wait = [&](const std::string& what) {
    io.restart();
    while (!done) {
      if (cancelled && cancelled->load()) {
        beast::error_code ignored;
        socket.close(ignored);
        io.restart();
        io.run_for(std::chrono::milliseconds(50));
        throw std::runtime_error(what + ": interrupted");
      }
      const auto now = std::chrono::steady_clock::now();
      if (now >= deadline) {
        beast::error_code ignored;
        socket.close(ignored);
        io.restart();
        io.run_for(std::chrono::milliseconds(50));
        throw std::runtime_error(what + ": no response within " + std::to_string(timeout.count()) +
                                 " ms");
      }
      io.run_one_until(std::min(deadline, now + std::chrono::milliseconds(20)));
    }
  };

  tcp::resolver::results_type endpoints;
  try {
    tcp::resolver resolver(io);
    endpoints = resolver.resolve(host, std::to_string(port));
  } catch (const std::exception& e) {
    throw std::runtime_error("cannot reach " + where + ": " + e.what());
  }
  asio::async_connect(socket, endpoints, [&](beast::error_code e, const tcp::endpoint&) {
    error = e;
    done = true;
  });
  wait("cannot reach " + where + " (connecting)");
  if (error) throw std::runtime_error("cannot reach " + where + ": " + error.message());

  http::request<http::string_body> request{http::string_to_verb(method), target, 11};
  request.set(http::field::host, host + ":" + std::to_string(port));
  for (const auto& [name, value] : headers) request.set(name, value);
  if (!body.empty() && !headers.count("Content-Type")) {
    request.set(http::field::content_type, "application/json");
  }
  request.body() = body;
  request.prepare_payload();
  done = false;
  beast::flat_buffer buffer;
  http::response_parser<http::string_body> parser;
  parser.body_limit(max_body_bytes);
  http::async_write(socket, request, [&](beast::error_code e, std::size_t) {
    if (e) {
      error = e;
      done = true;
      return;
    }
    http::async_read(socket, buffer, parser, [&](beast::error_code e2, std::size_t) {
      error = e2;
      done = true;
    });
  });
  wait(method + " " + target);
  if (error) throw std::runtime_error(method + " " + target + ": " + error.message());
  const auto& response = parser.get();
  HttpResult result{static_cast<int>(response.result_int()),
                    std::string(response[http::field::content_type]), response.body(), {}};
  for (const auto& field : response) {
    std::string name(field.name_string());
    std::transform(name.begin(), name.end(), name.begin(),
                   [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
    result.headers[name] = std::string(field.value());
  }
  return result;
}

std::optional<FrameMessage> next_frame(WsClient& ws, const std::string& camera,
                                       std::int64_t after_ms, std::chrono::milliseconds timeout,
                                       std::chrono::milliseconds quiet) {
  const auto deadline = std::chrono::steady_clock::now() + timeout;
  while (std::chrono::steady_clock::now() < deadline) {
    const auto m = ws.read(quiet);
    if (!m) return std::nullopt;
    if (!m->binary) continue;
    FrameMessage f = parse_frame_message(m->data);
    if (f.header["camera"] == camera && f.header["captured_ms"].get<std::int64_t>() > after_ms) {
      return f;
    }
  }
  return std::nullopt;
}

}  // namespace tra::station
