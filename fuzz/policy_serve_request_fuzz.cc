// The bytes a client sends `station policy-serve` on one connection: read as policy-serve reads
// them (Beast's parser with its 16 KiB header limit, a body limit of 1 MiB for fuzzing, a read
// buffer of twice the header limit, keep-alive requests one after another), each counted against
// the connection limits (a refusal answered with busy_answer), then what policy_serve.cc's answer()
// checks: the Host/Origin/Content-Type refusal (HostAllowList("127.0.0.1", {}, "fuzz-host")), the
// token, the endpoint and method, and the JSON body's fields as /act, /reset and /query read
// them: "session" and "instruction" strings, "proprio" and "object_state" (numbers_of), "image"
// and "goal.image" (image_of_numpy). The body is read whatever the checks before it said, so
// that every input reaches it; every error is serialised as the server answers it (json_text).
// Aborts (a finding) where an answer is not valid UTF-8 or does not parse back as JSON
// (fuzz_checks.h), an accepted image or array breaks its promises (numpy_checks.h), the busy
// answer is not a 503 with a JSON body, or the connection counts do not return to zero.

#include <chrono>
#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <optional>
#include <stdexcept>
#include <string>
#include <string_view>
#include <vector>

#include <boost/beast/core.hpp>
#include <boost/beast/http.hpp>

#include "base/utf8.h"
#include "fuzz_checks.h"
#include "http_read.h"
#include "net/connection_limits.h"
#include "net/http_target.h"
#include "net/request_guard.h"
#include "numpy_checks.h"
#include "policies/remote_protocol.h"

namespace http = boost::beast::http;
using namespace tra::station;
using nlohmann::json;
using tra::fuzz::check_error_answer;
using tra::fuzz::check_utf8;

namespace {

// policy_serve.cc's limits (the body's is --max-body-mb, 16 MB by default)
constexpr std::size_t kHeaderLimitBytes = 16 * 1024;
constexpr std::size_t kReadBufferBytes = 2 * kHeaderLimitBytes;
constexpr std::size_t kMaxBodyBytes = 1024 * 1024;
constexpr int kMaxRequestsPerInput = 4;

// the answer to a client past the connection limits: a 503 whose body says why
void check_busy_answer(const std::string& refusal) {
  const std::string answer = busy_answer("policy-serve is " + refusal);
  http::response_parser<http::string_body> parser;
  parser.eager(true);
  boost::beast::error_code error;
  parser.put(boost::asio::buffer(answer.data(), answer.size()), error);
  if (error || !parser.is_done()) std::abort();
  const auto& response = parser.get();
  if (response.result() != http::status::service_unavailable || response.keep_alive()) std::abort();
  if (valid_utf8(response.body()) != response.body()) std::abort();
  const json body = json::parse(response.body(), nullptr, false);
  if (body.is_discarded() || !body.is_object() || !body["error"].is_string()) std::abort();
}

// Served's field readers: the message of each refusal, as BadRequest carries it
void numbers_field(const json& body, const char* name, std::optional<std::size_t> size = std::nullopt) {
  if (!body.contains(name)) return check_error_answer(std::string("'") + name + "' is missing");
  try {
    const std::vector<double> values = tra::fuzz::checked_numbers(body[name]);
    if (size && values.size() != *size) {
      check_error_answer(std::string("'") + name + "' must hold 7 numbers (x y z roll pitch yaw gripper), not " +
                         std::to_string(values.size()));
    }
  } catch (const std::invalid_argument& e) {
    check_error_answer(std::string("'") + name + "': " + e.what());
  }
}

void image_field(const json& body) {
  if (!body.contains("image")) return check_error_answer("'image' is missing");
  try {
    (void)tra::fuzz::checked_image(body["image"]);
  } catch (const std::invalid_argument& e) {
    check_error_answer(std::string("'image': ") + e.what());
  }
}

void text_field(const json& body, const char* name) {
  if (!body.contains(name) || !body[name].is_string()) {
    return check_error_answer(std::string("'") + name + "' must be a string");
  }
  check_utf8(body[name].get<std::string>());
}

void check_body(const HttpRequest& request) {
  const json body = json::parse(request.body(), nullptr, false);
  if (!body.is_object()) return check_error_answer("the body must be a JSON object");
  if (body.contains("session")) {
    if (!body["session"].is_string()) {
      check_error_answer("'session' must be a string");
    } else {
      const std::string id = body["session"].get<std::string>();
      check_utf8(id);
      if (id.size() > 200) check_error_answer("'session' is longer than 200 characters");
    }
  }
  text_field(body, "instruction");  // /act, and /reset with an instruction
  image_field(body);                // /act and /query of a pixels policy
  numbers_field(body, "object_state");
  numbers_field(body, "proprio", 7);
  if (body.contains("goal")) {  // /reset with a goal observation
    const json& goal = body["goal"];
    if (!goal.is_object()) return check_error_answer("'goal' must be an observation object");
    image_field(goal);
    numbers_field(goal, "proprio", 7);
    numbers_field(goal, "object_state");
  } else if (!body.contains("instruction")) {
    check_error_answer("/reset takes {\"instruction\": TEXT} or {\"goal\": OBSERVATION}");
  }
}

void check_request(const HttpRequest& request, const HostAllowList& hosts, const std::string& peer) {
  check_utf8(request.target());
  check_utf8(request[http::field::host]);
  if (const auto why = request_refusal(request, hosts, "http")) check_error_answer(*why);
  // the token, on a clock the fuzzer advances (so that back-offs run out)
  static TokenGate gate("s3cret", 5);
  static TokenGate::Clock::time_point now{};
  now += std::chrono::milliseconds(250);
  const std::string_view header = request[http::field::authorization];
  const bool bearer = header.starts_with("Bearer ");
  const TokenGate::Verdict verdict = gate.check_bearer(peer, header, now);
  using Kind = TokenGate::Verdict::Kind;
  if (verdict.kind == Kind::kRight && header != "Bearer s3cret") std::abort();
  if ((verdict.kind == Kind::kMissing) == bearer) std::abort();
  if (verdict.kind == Kind::kBackedOff) {
    if (!(verdict.retry_after_s > 0 && verdict.retry_after_s <= 60)) std::abort();
    check_error_answer(TokenGate::refusal_message(verdict, peer));
  } else if (verdict.kind != Kind::kRight) {
    check_error_answer(std::string("this policy server needs its token (Authorization: Bearer T)") +
                       (verdict.kind == Kind::kWrong ? ": wrong token" : ""));
  }
  const std::string target(request.target());
  if (target != "/act" && target != "/reset" && target != "/query") {
    check_error_answer("no endpoint " + quoted_text(target) + " (POST /act, /reset, /query; GET /info)");
  }
  if (request.method() != http::verb::post) check_error_answer(target + " takes POST");
  check_body(request);
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string_view bytes(reinterpret_cast<const char*>(data), size);
  static const HostAllowList hosts("127.0.0.1", {}, "fuzz-host");
  static ConnectionCounts counts(3, 2);
  {
    std::vector<ConnectionCounts::Slot> slots;
    tra::fuzz::ConnectionReader reader(bytes, kHeaderLimitBytes, kMaxBodyBytes, kReadBufferBytes,
                                       std::size_t{64} << (size % 7));
    reader.read_requests(kMaxRequestsPerInput, [&](const HttpRequest& request) {
      // each request as the first of a connection of its own, from the address it names
      const std::string_view named = request["X-Fuzz-Peer"];
      const std::string peer = named.empty() ? "127.0.0.1" : std::string(named);
      ConnectionCounts::Admission admission = counts.admit(peer);
      if (counts.open() > counts.max_total()) std::abort();
      if (admission.slot) {
        slots.push_back(std::move(*admission.slot));
      } else {
        if (admission.refusal.empty()) std::abort();
        check_busy_answer(admission.refusal);
      }
      check_request(request, hosts, peer);
    }, check_error_answer);
  }
  if (counts.open() != 0) std::abort();
  return 0;
}
