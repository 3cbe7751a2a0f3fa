#pragma once
// How `station serve` and `station policy-serve` read requests from a connection, without the
// network: Beast's request parser with the header and body limits, fed from a read buffer of
// bounded size (Beast's flat_buffer with a max_size, which is what bounds a chunk-size line and
// its extensions), requests read one after another from the same bytes as a keep-alive client
// pipelines them, and the answer each read failure gets (http_target.h's read_failure_answer,
// which both servers answer with).

#include <algorithm>
#include <cstddef>
#include <cstdlib>
#include <optional>
#include <string>
#include <string_view>
#include <utility>

#include <boost/beast/core.hpp>
#include <boost/beast/http.hpp>

#include "net/http_target.h"

namespace tra::fuzz {

namespace http = boost::beast::http;
using boost::beast::error_code;

class ConnectionReader {
 public:
  ConnectionReader(std::string_view input, std::size_t header_limit, std::size_t body_limit,
                   std::size_t buffer_limit, std::size_t read_size)
      : input_(input), header_limit_(header_limit), body_limit_(body_limit),
        buffer_limit_(buffer_limit), read_size_(std::max<std::size_t>(read_size, 1)) {}

  /// The next request into `out`, or the error reading it ended with: end_of_stream when the
  /// input ended between requests, buffer_overflow when the buffer filled with no progress.
  error_code next(station::HttpRequest& out) {
    http::request_parser<http::string_body> parser;
    parser.header_limit(static_cast<std::uint32_t>(header_limit_));
    parser.body_limit(body_limit_);
    parser.eager(true);
    error_code error;
    for (;;) {
      if (!buffer_.empty()) {
        const std::size_t used = parser.put(boost::asio::buffer(buffer_.data(), buffer_.size()), error);
        // what Beast's read_some_op does with the answer of put()
        if (used > buffer_.size()) std::abort();
        buffer_.erase(0, used);
        if (error == http::error::need_more) {
          error = {};
          if (buffer_.size() >= buffer_limit_) return http::error::buffer_overflow;
        } else if (error) {
          return error;
        } else if (parser.is_done()) {
          out = parser.release();
          return {};
        } else if (used > 0 && !buffer_.empty()) {
          continue;
        }
      }
      if (input_.empty()) {  // the client closed its side
        if (!parser.got_some()) return http::error::end_of_stream;
        parser.put_eof(error);
        if (!error && parser.is_done()) {
          out = parser.release();
          return {};
        }
        return error ? error : http::error::partial_message;
      }
      const std::size_t room = buffer_limit_ - buffer_.size();
      if (room == 0) return http::error::buffer_overflow;
      const std::size_t n = std::min({room, input_.size(), read_size_});
      buffer_.append(input_.substr(0, n));
      input_.remove_prefix(n);
    }
  }

  /// What the server answers a read that failed with `error`, or nullopt when it just closes
  /// the connection (the client went away).
  std::optional<tra::station::HttpError> failure_answer(error_code error) const {
    return tra::station::read_failure_answer(error, body_limit_, header_limit_, buffer_limit_);
  }

  /// The bytes read from the client and not yet parsed (the most the buffer ever holds).
  std::size_t buffered() const { return buffer_.size(); }

  /// Reads up to `max_requests` requests as the server does on one keep-alive connection: each
  /// goes to `on_request`, until one does not keep the connection alive or a read fails; a failed
  /// read's answer message (none where the server just closes) goes to `on_failure`. Aborts when
  /// the buffer ever holds more than its limit.
  template <typename OnRequest, typename OnFailure>
  void read_requests(int max_requests, OnRequest on_request, OnFailure on_failure) {
    for (int i = 0; i < max_requests; ++i) {
      station::HttpRequest request;
      const error_code error = next(request);
      if (buffered() > buffer_limit_) std::abort();
      if (error) {
        if (const auto answer = failure_answer(error)) on_failure(answer->message);
        return;
      }
      on_request(request);
      if (!request.keep_alive()) return;
    }
  }

 private:
  std::string_view input_;
  std::size_t header_limit_, body_limit_, buffer_limit_, read_size_;
  std::string buffer_;
};

}  // namespace tra::fuzz
