// One HTTP request's bytes, as a client could send them: Beast's parser with the station's
// limits, then every check the station makes of a request before it reads a file or the index.
// Aborts (a finding) where a check breaks its promise: a static path that is absolute or climbs
// out of the web folder, a range outside the body.

#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <string_view>

#include <boost/beast/core.hpp>
#include <boost/beast/http.hpp>

#include "http_target.h"
#include "request_guard.h"

namespace http = boost::beast::http;
using namespace tra::station;

namespace {

void check_static_path(const Target& target, std::string_view raw) {
  try {
    const std::filesystem::path relative = static_file_path(target, raw);
    if (relative.is_absolute() || relative.has_root_name() || relative.has_root_directory()) std::abort();
    for (const auto& part : relative) {
      if (part == ".." || part == ".") std::abort();
    }
  } catch (const HttpError&) {
  }
}

void check_range(std::string_view header) {
  for (const std::size_t size : {std::size_t{0}, std::size_t{1}, std::size_t{1000}}) {
    const RangeRequest r = parse_range(header, size);
    if (r.kind == RangeRequest::Kind::kSpan && !(r.first <= r.last && r.last < size)) std::abort();
  }
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string_view bytes(reinterpret_cast<const char*>(data), size);
  static const HostAllowList hosts("127.0.0.1", {"lab.example"}, "fuzz-host");
  // the raw bytes as header values too: the checks take whatever a header holds
  (void)hosts.allows(bytes);
  (void)host_name_of(bytes);
  check_range(bytes);

  http::request_parser<http::string_body> parser;
  parser.body_limit(64 * 1024);
  parser.header_limit(16 * 1024);
  parser.eager(true);
  boost::beast::error_code error;
  parser.put(boost::asio::buffer(bytes.data(), bytes.size()), error);
  if (!error && !parser.is_done()) parser.put_eof(error);
  if (error || !parser.is_done()) return 0;
  const HttpRequest& request = parser.get();
  (void)request_refusal(request, hosts, "http");
  (void)request_refusal(request, hosts, "https");
  check_range(request[http::field::range]);
  try {
    const Target target = parse_target(request.target());
    check_static_path(target, request.target());
    (void)query_value(target, "scene");
    (void)query_int(target, "limit", 100, 1, 10000);
    for (const auto& [key, value] : target.query) (void)percent_encode(key + value);
  } catch (const HttpError&) {
  }
  return 0;
}
