// The bytes a client sends `station serve` on one connection: read as the server reads them
// (Beast's parser with the station's header limit, a bounded read buffer, keep-alive requests one
// after another), then every check the station makes of a request before it reads a file or the
// index, and the error answer each refusal, HttpError and read failure gets, built from the
// target, query values, ids and headers as server.cc builds them and serialised as it does
// (json_text). Also the token check of `Authorization: Bearer`, and the UTF-8 helpers on the raw
// bytes and on every decoded piece.
// Aborts (a finding) where a check breaks its promise: a static path that is absolute or climbs
// out of the web folder, a range outside the body, an answer that is not valid UTF-8 or does not
// parse back as JSON (fuzz_checks.h), a right token refused or a back-off outside (0, 60] s.

#include <chrono>
#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <string>
#include <string_view>
#include <tuple>

#include <boost/beast/core.hpp>
#include <boost/beast/http.hpp>

#include "base/utf8.h"
#include "fuzz_checks.h"
#include "http_read.h"
#include "net/http_target.h"
#include "net/request_guard.h"

namespace http = boost::beast::http;
using namespace tra::station;
using tra::fuzz::check_error_answer;
using tra::fuzz::check_utf8;
using nlohmann::json;

namespace {

// server.cc's limits
constexpr std::size_t kHeaderLimitBytes = 16 * 1024;
constexpr std::size_t kReadBufferBytes = 2 * kHeaderLimitBytes;
constexpr std::size_t kMaxMessageBytes = 64 * 1024;  // a fuzzing-sized --max-message-bytes
constexpr int kMaxRequestsPerInput = 4;

// sim::is_valid_episode_id and server.cc's is_scene_name, which the fuzzer does not link
bool is_id(std::string_view id) {
  if (id.empty() || id.size() > 64) return false;
  for (const char c : id) {
    if (!((c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') || (c >= '0' && c <= '9') || c == '_' || c == '-')) {
      return false;
    }
  }
  return true;
}

void check_static_path(const Target& target, std::string_view raw) {
  try {
    const std::filesystem::path relative = static_file_path(target, raw);
    if (relative.is_absolute() || relative.has_root_name() || relative.has_root_directory()) std::abort();
    for (const auto& part : relative) {
      if (part == ".." || part == ".") std::abort();
    }
  } catch (const HttpError& e) {
    check_error_answer(e.message);
  }
}

void check_range(std::string_view header) {
  for (const std::size_t size : {std::size_t{0}, std::size_t{1}, std::size_t{1000}}) {
    const RangeRequest r = parse_range(header, size);
    if (r.kind == RangeRequest::Kind::kSpan && !(r.first <= r.last && r.last < size)) std::abort();
  }
}

// server.cc's require_token, on a clock the fuzzer advances (so that back-offs run out)
void check_token(std::string_view authorization, const std::string& peer) {
  static TokenGate gate("s3cret", 5);
  static TokenGate::Clock::time_point now{};
  now += std::chrono::milliseconds(250);
  const std::string what = "scoring";
  const bool bearer = authorization.starts_with("Bearer ");
  const std::string_view presented = bearer ? authorization.substr(7) : std::string_view{};
  if (constant_time_equal(presented, "s3cret") != (presented == "s3cret")) std::abort();
  const TokenGate::Verdict verdict = gate.check_bearer(peer, authorization, now);
  switch (verdict.kind) {
    case TokenGate::Verdict::Kind::kRight:
      if (!bearer || presented != "s3cret") std::abort();
      break;
    case TokenGate::Verdict::Kind::kMissing:
      if (bearer) std::abort();
      check_error_answer(what + " needs the station's token (Authorization: Bearer T)");
      break;
    case TokenGate::Verdict::Kind::kBackedOff:
      if (!(verdict.retry_after_s > 0 && verdict.retry_after_s <= 60)) std::abort();
      check_error_answer(TokenGate::refusal_message(verdict, peer));
      break;
    case TokenGate::Verdict::Kind::kWrong:
      if (presented == "s3cret") std::abort();
      check_error_answer(what + " needs the station's token (Authorization: Bearer T): wrong token");
      break;
  }
}

// the messages handle_http and handle_api build from the target's pieces
void check_api_messages(const HttpRequest& request, const Target& target) {
  const std::string_view raw = request.target();
  check_error_answer("no API endpoint " + quoted_text(raw));
  check_error_answer("no such page " + quoted_text(raw) + " (the web UI is not built: run `make`)");
  check_error_answer("no such episode resource " + quoted_text(raw));
  check_error_answer("use GET for " + shown(raw));
  check_error_answer("the WebSocket is at /ws, not " + shown(raw));
  for (const auto& [key, value] : target.query) {
    check_utf8(key);
    check_utf8(value);
    check_error_answer("query '" + key + "': expected true or false, got " + quoted_text(value));
    check_error_answer("query " + quoted_text(key) + ": expected mujoco or bullet, got " + quoted_text(value));
    (void)percent_encode(key + value);
    if (percent_decode(percent_encode(key)) != key) std::abort();
  }
  for (const char* key : {"success", "physics", "scene", "task", "driver", "kind", "human", "suite_run"}) {
    if (const auto value = query_value(target, key)) {
      if (value->empty()) std::abort();
      check_error_answer("invalid scene name " + quoted_text(*value));
    }
  }
  for (const auto& [key, lo, hi] : {std::tuple{"limit", 1, 1000}, std::tuple{"offset", 0, 1 << 30}}) {
    try {
      const int value = query_int(target, key, lo, lo, hi);
      if (value < lo || value > hi) std::abort();
    } catch (const HttpError& e) {
      check_error_answer(e.message);
    }
  }
  const auto& s = target.segments;
  for (std::size_t i = 0; i < s.size(); ++i) {
    const std::string& id = s[i];
    check_utf8(id);
    if (!is_id(id)) {
      check_error_answer("invalid episode id " + quoted_text(id) + ": ids are 1-64 characters of A-Z a-z 0-9 _ -");
      check_error_answer("invalid run id " + quoted_text(id) + ": ids are 1-64 characters of A-Z a-z 0-9 _ -");
    }
    check_error_answer("no policy " + quoted_text(id) + " is loaded");
    check_error_answer("policy " + quoted_text(id) + " has no training metrics (/no/such/file)");
    // the raw segment in a message, as the frame index one holds it: json_text must cope
    check_error_answer("frame index must be a number or 'last', not '" + id + "'");
    check_error_answer("no episode '" + id + "'");
  }
  // a score POST's body, read as handle_api reads it
  const json body = json::parse(request.body(), nullptr, false);
  if (!body.is_discarded() && body.is_object()) {
    for (const char* key : {"label", "note", "scorer"}) {
      if (body.contains(key) && !body[key].is_null() && !body[key].is_string()) {
        check_error_answer(std::string("'") + key + "' must be a string");
      } else if (body.contains(key) && body[key].is_string()) {
        check_utf8(body[key].get<std::string>());
      }
    }
    (void)tra::fuzz::check_json_text(body);
  }
}

void check_request(const HttpRequest& request, const HostAllowList& hosts) {
  for (const auto field : {http::field::host, http::field::origin, http::field::content_type,
                           http::field::authorization, http::field::range}) {
    check_utf8(request[field]);
  }
  for (const std::string_view scheme : {"http", "https"}) {
    if (const auto why = request_refusal(request, hosts, scheme)) check_error_answer(*why);
  }
  if (const auto why = cross_site_refusal(request.method_string(), request[http::field::content_type],
                                          request[http::field::origin], request[http::field::host], "http")) {
    check_error_answer(*why);
  }
  if (const auto why = websocket_origin_refusal(request[http::field::origin], request[http::field::host], "http")) {
    check_error_answer(*why);
  }
  check_range(request[http::field::range]);
  const std::string_view peer_header = request["X-Fuzz-Peer"];
  check_token(request[http::field::authorization], peer_header.empty() ? "127.0.0.1" : std::string(peer_header));
  check_utf8(request.target());
  try {
    const Target target = parse_target(request.target());
    check_static_path(target, request.target());
    check_api_messages(request, target);
  } catch (const HttpError& e) {
    check_error_answer(e.message);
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
  check_utf8(bytes.substr(0, 512));

  // the connection's requests, read through a buffer of the station's size in reads of a size
  // that varies with the input, so that Beast's parser is also fed in pieces
  tra::fuzz::ConnectionReader reader(bytes, kHeaderLimitBytes, kMaxMessageBytes, kReadBufferBytes,
                                     std::size_t{64} << (size % 7));
  reader.read_requests(
      kMaxRequestsPerInput, [&](const HttpRequest& request) { check_request(request, hosts); },
      check_error_answer);
  return 0;
}
