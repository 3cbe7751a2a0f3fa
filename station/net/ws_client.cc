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

// runs the io_context until `done` or the timeout; on a timeout cancels what is pending
bool run_until(asio::io_context& io, const bool& done, std::chrono::milliseconds timeout,
               tcp::socket& socket) {
  if (run_for(io, done, timeout)) return true;
  beast::error_code ignored;
  socket.cancel(ignored);
  io.restart();
  io.run_for(std::chrono::milliseconds(200));
  return false;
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
    : impl_(std::make_unique<Impl>()) {
  const std::string where = "ws://" + host + ":" + std::to_string(port) + path;
  try {
    tcp::resolver resolver(impl_->io);
    asio::connect(impl_->ws.next_layer(), resolver.resolve(host, std::to_string(port)));
    impl_->ws.set_option(websocket::stream_base::decorator([origin](websocket::request_type& r) {
      if (!origin.empty()) r.set(http::field::origin, origin);
    }));
    websocket::response_type response;
    beast::error_code error;
    impl_->ws.handshake(response, host + ":" + std::to_string(port), path, error);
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
  // written asynchronously, beside a read that may be pending (and answering a ping)
  bool done = false;
  beast::error_code error;
  impl_->ws.text(true);
  impl_->ws.async_write(asio::buffer(text), [&](beast::error_code e, std::size_t) {
    error = e;
    done = true;
  });
  if (!run_until(impl_->io, done, std::chrono::seconds(30), impl_->ws.next_layer())) {
    impl_->closed = true;
    throw std::runtime_error("WebSocket write of " + std::to_string(text.size()) +
                             " bytes did not finish in 30 s");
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
