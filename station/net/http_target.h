#pragma once
// The parts of HTTP request handling that read what a client sent before any file, index or
// session is touched: the target's path and query, a Range header, the static file a path
// names, and the Host/Origin refusal. Free of the station's other libraries, so that the
// fuzzer (fuzz/) builds them alone.

#include <cstddef>
#include <filesystem>
#include <map>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include <boost/beast/http.hpp>

#include "net/request_guard.h"

namespace tra::station {

using HttpRequest = boost::beast::http::request<boost::beast::http::string_body>;

/// An error a handler turns into `{"error": message}` with its status.
struct HttpError {
  boost::beast::http::status status;
  std::string message;
};

/// Throws HttpError{status, message}.
[[noreturn]] void fail(boost::beast::http::status status, std::string message);

/// What a Range header asks of a body of `size` bytes: the whole body (no header, another unit,
/// several ranges or a malformed one, all of which RFC 9110 lets a server ignore), the inclusive
/// byte span [first, last] (first <= last < size), or nothing it holds (416).
struct RangeRequest {
  enum class Kind { kWhole, kSpan, kUnsatisfiable } kind = Kind::kWhole;
  std::size_t first = 0, last = 0;
};
RangeRequest parse_range(std::string_view header, std::size_t size);

/// %XX escapes decoded (two hex digits each) and '+' as a space; throws HttpError 400 for a
/// malformed escape.
std::string percent_decode(std::string_view text);
/// Everything but RFC 3986's unreserved characters escaped.
std::string percent_encode(std::string_view text);

/// A request target: its path split at '/' (empty segments dropped) and decoded, and its query.
struct Target {
  std::vector<std::string> segments;
  std::map<std::string, std::string> query;
};
/// Throws HttpError 400 for a target that is not a path ("/..."), or a malformed escape.
Target parse_target(std::string_view target);
/// A query parameter's value; nullopt when absent or empty.
std::optional<std::string> query_value(const Target& t, const std::string& key);
/// A whole-number query parameter in [lo, hi] (`fallback` when absent); throws HttpError 400
/// naming the parameter otherwise.
int query_int(const Target& t, const std::string& key, int fallback, int lo, int hi);

/// The file, relative to the web folder, that a path outside /api names ("index.html" for
/// "/"). Throws HttpError 400 for a segment that could leave the folder: "." or "..", and any
/// with '/', '\\' or NUL in it once decoded (`%2F` included), so the result is always relative
/// and below the folder.
std::filesystem::path static_file_path(const Target& target, std::string_view raw_target);

/// What a server answers a request Beast could not read (`error` from its request parser), or
/// nullopt when it should just close the connection (the client went away or stalled): 413 past
/// `max_body_bytes`, 431 for a request line and headers over `header_limit_bytes` or a line (a
/// header, a chunk's size line) that overflows its read buffer of `read_buffer_bytes`, 400 for
/// anything else malformed. Shared by `station serve` and `station policy-serve`.
std::optional<HttpError> read_failure_answer(boost::beast::error_code error, std::size_t max_body_bytes,
                                             std::size_t header_limit_bytes,
                                             std::size_t read_buffer_bytes);

/// Sets what every response carries: no other page may frame it (X-Frame-Options: DENY,
/// Content-Security-Policy: frame-ancestors 'none'), and no browser may guess another type
/// (X-Content-Type-Options: nosniff).
void set_protective_headers(boost::beast::http::response<boost::beast::http::string_body>& response);

/// Why the station refuses a request before handling it (403), or nullopt: a Host it does not
/// answer to, a cross-site write, or a WebSocket upgrade from a foreign page (request_guard.h).
std::optional<std::string> request_refusal(const HttpRequest& request, const HostAllowList& hosts,
                                           std::string_view scheme);

}  // namespace tra::station
