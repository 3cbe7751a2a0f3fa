#pragma once
// What a server does with a connection it accepts, shared by `station serve` and `station
// policy-serve`: the address it counts it under (connection_limits.h), the answer to one past its
// limits (503 at once, then a short drain of what the client sent, so that closing does not reset
// the connection before the client has read the answer, then close), and when to wait before it
// accepts again.

#include <array>
#include <chrono>
#include <memory>
#include <string>
#include <type_traits>
#include <utility>

#include <boost/asio.hpp>
#include <boost/asio/ssl.hpp>
#include <boost/beast/core.hpp>
#include <boost/beast/ssl.hpp>

#include "net/connection_limits.h"

namespace tra::station {

/// The remote address of a socket ("?" once it has gone).
inline std::string peer_address(const boost::asio::ip::tcp::socket& socket) {
  boost::beast::error_code error;
  const auto endpoint = socket.remote_endpoint(error);
  return error ? std::string("?") : endpoint.address().to_string();
}

/// Whether an accept failed for want of file descriptors or memory: accepting again at once
/// would fail again at once, and spin, so a server waits a little first.
inline bool out_of_descriptors(const boost::beast::error_code& error) {
  return error == boost::asio::error::no_descriptors ||
         error == boost::asio::error::no_buffer_space || error == boost::asio::error::no_memory;
}

/// One refused connection over `Stream` (beast::tcp_stream, or beast::ssl_stream of one, whose
/// TLS handshake comes first); it owns itself through start() and is gone within 2 s.
template <class Stream>
class BusyConnection final : public std::enable_shared_from_this<BusyConnection<Stream>> {
 public:
  /// `message`: what the 503's `{"error": ...}` says.
  BusyConnection(Stream stream, const std::string& message)
      : stream_(std::move(stream)), answer_(busy_answer(message)) {}

  void start() {
    boost::beast::get_lowest_layer(stream_).expires_after(std::chrono::seconds(2));
    if constexpr (kTls) {
      stream_.async_handshake(boost::asio::ssl::stream_base::server,
                              [self = this->shared_from_this()](boost::beast::error_code error) {
                                if (!error) self->answer();
                              });
    } else {
      answer();
    }
  }

 private:
  static constexpr bool kTls =
      std::is_same_v<Stream, boost::beast::ssl_stream<boost::beast::tcp_stream>>;

  void answer() {
    boost::asio::async_write(
        stream_, boost::asio::buffer(answer_),
        [self = this->shared_from_this()](boost::beast::error_code error, std::size_t) {
          if (error) return;
          boost::beast::error_code ignored;
          boost::beast::get_lowest_layer(self->stream_)
              .socket()
              .shutdown(boost::asio::ip::tcp::socket::shutdown_send, ignored);
          self->drain();
        });
  }

  void drain() {
    stream_.async_read_some(
        boost::asio::buffer(scratch_),
        [self = this->shared_from_this()](boost::beast::error_code error, std::size_t) {
          if (!error) self->drain();
        });
  }

  Stream stream_;
  std::string answer_;
  std::array<char, 1024> scratch_{};
};

}  // namespace tra::station
