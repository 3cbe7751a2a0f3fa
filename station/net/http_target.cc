#include "net/http_target.h"

#include <algorithm>
#include <cctype>
#include <charconv>
#include <cstdio>

#include <boost/beast/websocket.hpp>

#include "base/utf8.h"

namespace tra::station {

namespace http = boost::beast::http;
namespace websocket = boost::beast::websocket;

void fail(http::status status, std::string message) { throw HttpError{status, std::move(message)}; }

RangeRequest parse_range(std::string_view header, std::size_t size) {
  constexpr std::string_view kUnit = "bytes=";
  if (!header.starts_with(kUnit) || header.find(',') != std::string_view::npos) return {};
  const std::string_view spec = header.substr(kUnit.size());
  const std::size_t dash = spec.find('-');
  if (dash == std::string_view::npos) return {};
  auto number = [](std::string_view text) -> std::optional<std::size_t> {
    std::size_t value = 0;
    const auto [end, error] = std::from_chars(text.data(), text.data() + text.size(), value);
    if (text.empty() || error != std::errc() || end != text.data() + text.size()) return std::nullopt;
    return value;
  };
  const std::string_view from = spec.substr(0, dash), to = spec.substr(dash + 1);
  RangeRequest range{RangeRequest::Kind::kSpan};
  if (from.empty()) {  // the last N bytes
    const auto suffix = number(to);
    if (!suffix) return {};
    if (*suffix == 0 || size == 0) return {RangeRequest::Kind::kUnsatisfiable};
    range.first = size - std::min(*suffix, size);
    range.last = size - 1;
    return range;
  }
  const auto first = number(from);
  const auto last = to.empty() ? first : number(to);  // an open end runs to the end
  if (!first || !last || *last < *first) return {};
  if (*first >= size) return {RangeRequest::Kind::kUnsatisfiable};
  range.first = *first;
  range.last = to.empty() ? size - 1 : std::min(*last, size - 1);
  return range;
}

std::string percent_decode(std::string_view text) {
  std::string out;
  for (std::size_t i = 0; i < text.size(); ++i) {
    if (text[i] == '+') {
      out.push_back(' ');
    } else if (text[i] == '%') {
      // two hex digits; from_chars alone would take a sign ("%-1")
      const bool hex = i + 2 < text.size() && std::isxdigit(static_cast<unsigned char>(text[i + 1])) &&
                       std::isxdigit(static_cast<unsigned char>(text[i + 2]));
      if (!hex) fail(http::status::bad_request, "bad percent escape in the URL");
      int value = 0;
      std::from_chars(text.data() + i + 1, text.data() + i + 3, value, 16);
      out.push_back(static_cast<char>(value));
      i += 2;
    } else {
      out.push_back(text[i]);
    }
  }
  return out;
}

// a path segment with everything but RFC 3986's unreserved characters escaped
std::string percent_encode(std::string_view text) {
  std::string out;
  for (const char c : text) {
    const bool unreserved = std::isalnum(static_cast<unsigned char>(c)) || c == '-' ||
                            c == '_' || c == '.' || c == '~';
    if (unreserved) {
      out.push_back(c);
    } else {
      char escaped[4];
      std::snprintf(escaped, sizeof escaped, "%%%02X", static_cast<unsigned char>(c));
      out += escaped;
    }
  }
  return out;
}


Target parse_target(std::string_view target) {
  if (!target.starts_with('/')) {
    fail(http::status::bad_request, "request target " + quoted_text(target) + " is not a path");
  }
  Target t;
  const std::size_t question = target.find('?');
  const std::string_view path = target.substr(0, question);
  std::size_t start = 1;
  while (start <= path.size()) {
    const std::size_t slash = path.find('/', start);
    const std::string_view part = path.substr(start, slash == std::string_view::npos ? std::string_view::npos : slash - start);
    if (!part.empty()) t.segments.push_back(percent_decode(part));
    if (slash == std::string_view::npos) break;
    start = slash + 1;
  }
  if (question != std::string_view::npos) {
    std::string_view rest = target.substr(question + 1);
    while (!rest.empty()) {
      const std::size_t amp = rest.find('&');
      const std::string_view pair = rest.substr(0, amp);
      const std::size_t eq = pair.find('=');
      t.query[percent_decode(pair.substr(0, eq))] =
          eq == std::string_view::npos ? "" : percent_decode(pair.substr(eq + 1));
      if (amp == std::string_view::npos) break;
      rest = rest.substr(amp + 1);
    }
  }
  return t;
}

std::optional<std::string> query_value(const Target& t, const std::string& key) {
  const auto it = t.query.find(key);
  if (it == t.query.end() || it->second.empty()) return std::nullopt;
  return it->second;
}

int query_int(const Target& t, const std::string& key, int fallback, int lo, int hi) {
  const auto text = query_value(t, key);
  if (!text) return fallback;
  int value = 0;
  const auto [end, error] = std::from_chars(text->data(), text->data() + text->size(), value);
  if (error != std::errc() || end != text->data() + text->size() || value < lo || value > hi) {
    fail(http::status::bad_request, "query '" + key + "': expected a whole number in [" +
                                        std::to_string(lo) + ", " + std::to_string(hi) + "], got " +
                                        quoted_text(*text));
  }
  return value;
}


std::filesystem::path static_file_path(const Target& target, std::string_view raw_target) {
  std::filesystem::path relative;
  for (const std::string& s : target.segments) {
    // a decoded '/' ("%2F") would make the segment absolute, and `web_dir / "/etc/passwd"` is
    // "/etc/passwd"
    if (s == ".." || s == "." || s.find_first_of(std::string_view("/\\\0", 3)) != std::string::npos) {
      fail(http::status::bad_request, "invalid path " + quoted_text(raw_target, 200));
    }
    relative /= s;
  }
  return relative.empty() ? std::filesystem::path("index.html") : relative;
}

std::optional<HttpError> read_failure_answer(boost::beast::error_code error, std::size_t max_body_bytes,
                                             std::size_t header_limit_bytes,
                                             std::size_t read_buffer_bytes) {
  if (error == http::error::body_limit) {
    return HttpError{http::status::payload_too_large,
                     "request body larger than " + std::to_string(max_body_bytes) + " bytes"};
  }
  if (error == http::error::header_limit) {
    return HttpError{http::status::request_header_fields_too_large,
                     "request line and headers larger than " + std::to_string(header_limit_bytes) +
                         " bytes"};
  }
  if (error == http::error::buffer_overflow) {
    return HttpError{http::status::request_header_fields_too_large,
                     "a request line, header or chunk line longer than " +
                         std::to_string(read_buffer_bytes) + " bytes"};
  }
  if (error.category() == http::make_error_code(http::error::bad_method).category() &&
      error != http::error::end_of_stream && error != http::error::partial_message &&
      error != http::error::need_more && error != http::error::need_buffer) {
    return HttpError{http::status::bad_request, "malformed request: " + error.message()};
  }
  return std::nullopt;
}

void set_protective_headers(http::response<http::string_body>& response) {
  response.set(http::field::x_frame_options, "DENY");
  response.set("Content-Security-Policy", "frame-ancestors 'none'");
  response.set("X-Content-Type-Options", "nosniff");
}

std::optional<std::string> request_refusal(const HttpRequest& request, const HostAllowList& hosts,
                                           std::string_view scheme) {
  const std::string_view host = request[http::field::host];
  if (!hosts.allows(host)) {
    return "Host " + quoted_text(host, 200) +
           " is not a name of this station (start it with --allow-host NAME to answer to one)";
  }
  if (websocket::is_upgrade(request)) {
    return websocket_origin_refusal(request[http::field::origin], host, scheme);
  }
  return cross_site_refusal(request.method_string(), request[http::field::content_type],
                            request[http::field::origin], host, scheme);
}

}  // namespace tra::station
