// The web UI's static files (their paths and types), and the byte answers with ranges that the
// resources also give for images, charts and videos.

#include "server/resources.h"

#include <fstream>
#include <map>
#include <sstream>
#include <utility>

#include "base/utf8.h"

namespace tra::station {

namespace http = boost::beast::http;
namespace fs = std::filesystem;

// A 200 with the body, or for a GET with a Range header the 206 of the span it asks for (how a
// browser's <video> seeks) or a 416 naming the size.
Response bytes_response(const Request& request, const std::string& content_type, std::string body,
                        bool cacheable) {
  Response response{http::status::ok, request.version()};
  response.set(http::field::content_type, content_type);
  response.set(http::field::cache_control, cacheable ? "max-age=3600" : "no-store");
  response.set(http::field::accept_ranges, "bytes");
  response.keep_alive(request.keep_alive());
  const auto header = request.find(http::field::range);
  const RangeRequest range = request.method() == http::verb::get && header != request.end()
                                 ? parse_range(header->value(), body.size())
                                 : RangeRequest{};
  const std::string size = std::to_string(body.size());
  switch (range.kind) {
    case RangeRequest::Kind::kWhole:
      response.body() = std::move(body);
      break;
    case RangeRequest::Kind::kSpan:
      response.result(http::status::partial_content);
      response.set(http::field::content_range, "bytes " + std::to_string(range.first) + "-" +
                                                   std::to_string(range.last) + "/" + size);
      response.body() = body.substr(range.first, range.last - range.first + 1);
      break;
    case RangeRequest::Kind::kUnsatisfiable:
      response.result(http::status::range_not_satisfiable);
      response.set(http::field::content_range, "bytes */" + size);
      break;
  }
  response.prepare_payload();
  return response;
}

std::string content_type_of(const fs::path& path) {
  static const std::map<std::string, std::string> types = {
      {".html", "text/html; charset=utf-8"},
      {".js", "text/javascript; charset=utf-8"},
      {".css", "text/css; charset=utf-8"},
      {".json", "application/json"},
      {".png", "image/png"},
      {".jpg", "image/jpeg"},
      {".svg", "image/svg+xml"},
      {".map", "application/json"},
      {".mp4", "video/mp4"},
      {".webm", "video/webm"},
      {".ico", "image/x-icon"}};
  const auto it = types.find(path.extension().string());
  return it == types.end() ? "application/octet-stream" : it->second;
}

std::optional<std::string> read_file(const fs::path& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) return std::nullopt;
  std::ostringstream bytes;
  bytes << in.rdbuf();
  return bytes.str();
}

Response static_file_response(const Request& request, const Target& target,
                              const fs::path& web_dir) {
  if (request.method() != http::verb::get && request.method() != http::verb::head) {
    fail(http::status::method_not_allowed, "only GET is served outside /api");
  }
  const fs::path file = web_dir / static_file_path(target, request.target());
  const auto body = read_file(file);
  if (!body || fs::is_directory(file)) {
    fail(http::status::not_found,
         "no such page " + quoted_text(request.target()) +
             (fs::exists(web_dir / "index.html") ? "" : " (the web UI is not built: run `make`)"));
  }
  return bytes_response(request, content_type_of(file), *body, false);
}

}  // namespace tra::station
