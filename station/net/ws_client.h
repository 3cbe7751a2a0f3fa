#pragma once

#include <atomic>
#include <chrono>
#include <cstddef>
#include <cstdint>
#include <functional>
#include <map>
#include <memory>
#include <optional>
#include <string>

#include <nlohmann/json.hpp>

namespace tra::station {

/// A WebSocket client of the station for tests, benchmarks and tools: one connection, every
/// operation bounded by a timeout. Not thread-safe; not copyable.
class WsClient final {
 public:
  struct Message {
    bool binary = false;
    std::string data;
  };

  /// How a connection is opened.
  struct Options {
    std::string path = "/ws";
    std::string origin;                          ///< sent as the Origin header when not empty
    std::map<std::string, std::string> headers;  ///< further handshake headers (Authorization)
    /// bounds connecting and the handshake together
    std::chrono::milliseconds timeout{30000};
    /// when given, polled every 20 ms while connecting: once it holds, the connect gives up
    const std::atomic<bool>* cancelled = nullptr;
    /// the largest message read() takes (0: Beast's default, 16 MB); a larger one closes
    std::size_t max_message_bytes = 0;
  };

  /// Connects to ws://host:port/path, sending `origin` as the Origin header when not empty.
  /// Throws std::runtime_error naming the address and the reason (refused, 403, ...).
  WsClient(const std::string& host, std::uint16_t port, const std::string& path = "/ws",
           const std::string& origin = "");
  /// Connects as `options` say; throws std::runtime_error naming the address and the reason
  /// (refused, 403, no response within the time-out, interrupted).
  WsClient(const std::string& host, std::uint16_t port, const Options& options);
  ~WsClient();
  WsClient(const WsClient&) = delete;
  WsClient& operator=(const WsClient&) = delete;

  /// Throws std::runtime_error when the message is not written within 30 s or the connection
  /// fails.
  void send_text(const std::string& text);
  void send_json(const nlohmann::json& message) { send_text(message.dump()); }
  /// A binary message; throws std::runtime_error when it is not written within `timeout`, when
  /// `cancelled` (polled every 20 ms, when given) comes to hold first, or the connection fails.
  /// A write that did not finish leaves the connection closed().
  void send_binary(const std::string& data,
                   std::chrono::milliseconds timeout = std::chrono::seconds(30),
                   const std::atomic<bool>* cancelled = nullptr);
  /// The next message, or nullopt if none came within `timeout` (the connection stays open, and
  /// the next call goes on waiting for the same message) or the connection closed (closed()
  /// then holds, and every later call returns nullopt).
  std::optional<Message> read(std::chrono::milliseconds timeout);
  /// The next JSON text event of `type` (skipping frames and other events), or nullopt.
  std::optional<nlohmann::json> wait_event(const std::string& type, std::chrono::milliseconds timeout);
  /// The first event of `type` for which `until` holds within `timeout`, or nullopt; `last`
  /// (when given) receives the last event of that type seen, to say what came instead.
  std::optional<nlohmann::json> wait_event_until(
      const std::string& type, const std::function<bool(const nlohmann::json&)>& until,
      std::chrono::milliseconds timeout, nlohmann::json* last = nullptr);
  bool closed() const;
  /// Once closed(): the code of the peer's close frame (1000 normal, 1011 a server error, ...;
  /// 0 when the connection ended without one) and its reason, and what ended the read.
  int close_code() const;
  std::string close_reason() const;
  std::string close_error() const;

 private:
  void send(const std::string& data, bool binary, std::chrono::milliseconds timeout,
            const std::atomic<bool>* cancelled);

  struct Impl;
  std::unique_ptr<Impl> impl_;
};

/// A frame message split into its JSON header and JPEG bytes; throws std::invalid_argument for
/// a message that does not follow docs/api.md's layout.
struct FrameMessage {
  nlohmann::json header;
  std::string jpeg;
};
FrameMessage parse_frame_message(const std::string& message);

/// The next frame of `camera` that `ws` receives captured after `after_ms` (the server's clock),
/// skipping text events and other cameras; nullopt when none comes within `timeout`, or when
/// nothing at all arrives for `quiet`.
std::optional<FrameMessage> next_frame(WsClient& ws, const std::string& camera,
                                       std::int64_t after_ms = 0,
                                       std::chrono::milliseconds timeout = std::chrono::seconds(10),
                                       std::chrono::milliseconds quiet = std::chrono::seconds(2));

/// An HTTP response as a client sees it.
struct HttpResult {
  int status = 0;
  std::string content_type;
  std::string body;
  std::map<std::string, std::string> headers;  ///< every header, the names in lower case
};

/// One HTTP/1.1 request (GET unless `method` says otherwise) with extra headers (e.g.
/// Authorization, Range). `timeout` bounds the whole exchange, connecting included (a server
/// whose accept queue is full does not hold it longer); `cancelled`, when given, is polled
/// every 20 ms and ends the request early once it holds. Throws std::runtime_error naming what
/// happened when the server cannot be reached, does not answer in time or the request was
/// cancelled; an answer larger than `max_body_bytes` is an error too.
HttpResult http_request(const std::string& host, std::uint16_t port, const std::string& target,
                        const std::string& method = "GET", const std::string& body = "",
                        const std::map<std::string, std::string>& headers = {},
                        std::chrono::milliseconds timeout = std::chrono::seconds(30),
                        const std::atomic<bool>* cancelled = nullptr,
                        std::size_t max_body_bytes = 256 * 1024 * 1024);

}  // namespace tra::station
