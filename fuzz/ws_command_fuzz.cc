// One WebSocket text message, as a client could send it (any bytes: a frame that is not UTF-8
// too): the server's sorting of it (check_command), the hello's name and token, then the
// session's checks of the fields every command shares and of a teleop command; every error the
// server or the session would answer (check.error, each sim::InputError, the token refusals, the
// messages session.cc builds from a command's strings) serialised as the error event a viewer
// gets (json_text), and the pong with the client's "t".
// Aborts (a finding) where a check lets through what it promises to refuse (a non-finite or
// out-of-limit action, a gripper outside [0, 1], a seq past 9e15) or an event is not valid UTF-8
// or does not parse back as JSON (fuzz_checks.h).

#include <chrono>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <string>
#include <string_view>

#include "base/utf8.h"
#include "fuzz_checks.h"
#include "live/ws_command.h"
#include "net/request_guard.h"
#include "sim/base/error.h"

using namespace tra::station;
using tra::fuzz::check_error_event;
using tra::fuzz::check_json_text;
using tra::fuzz::check_utf8;
using nlohmann::json;

namespace {

// a command's string fields, as session.cc puts them in its messages
void check_session_messages(const json& m, const std::string& type) {
  const auto text = [&](const char* key) -> std::string {
    try {
      return string_or(m, key, "");
    } catch (const tra::sim::InputError& e) {
      check_error_event(e.what(), type);
      return "";
    }
  };
  const std::string driver = text("driver"), scene = text("scene"), policy = text("policy"),
                    conditioning = text("conditioning"), task = text("task");
  check_utf8(driver);
  check_utf8(scene);
  check_error_event("unknown driver '" + driver + "' (teleop, expert or policy)", type);
  check_error_event("no scene " + quoted_text(scene) + " (scenes: drawer, kitchen)", type);
  check_error_event("scene 'drawer' has no task '" + task + "'", type);
  check_error_event("no policy '" + policy + "' is loaded (loaded: tiny-tra)", type);
  check_error_event("'conditioning' must be language or goal, not '" + conditioning + "'", type);
  if (m.contains("goal") && m["goal"].is_object()) {
    check_error_event("goal 'source' must be task, episode or current, not '" +
                          (m["goal"].contains("source") && m["goal"]["source"].is_string()
                               ? m["goal"]["source"].get<std::string>()
                               : std::string()) + "'",
                      type);
  }
}

// the hello: the viewer's name as the server keeps it, and the token check with its refusals
void check_hello(const json& m, const std::string& type) {
  if (m.contains("name") && m["name"].is_string()) {
    const std::string name = utf8_excerpt(m["name"].get<std::string>(), 64);
    if (valid_utf8(name) != name) std::abort();
    (void)check_json_text({{"type", "viewers"}, {"names", {name}}});
  }
  static TokenGate gate("s3cret", 5);
  static TokenGate::Clock::time_point now{};
  now += std::chrono::milliseconds(250);
  const std::string presented =
      m.contains("token") && m["token"].is_string() ? m["token"].get<std::string>() : std::string();
  const TokenGate::Verdict verdict = gate.check("127.0.0.1", presented, now);
  if (verdict.kind == TokenGate::Verdict::Kind::kRight && presented != "s3cret") std::abort();
  if (verdict.kind == TokenGate::Verdict::Kind::kWrong && presented == "s3cret") std::abort();
  if (verdict.kind == TokenGate::Verdict::Kind::kBackedOff) {
    if (!(verdict.retry_after_s > 0 && verdict.retry_after_s <= 60)) std::abort();
    check_error_event(TokenGate::refusal_message(verdict, "127.0.0.1"), type);
  } else if (verdict.kind == TokenGate::Verdict::Kind::kWrong) {
    check_error_event("wrong token: this viewer may watch but not control", type);
  }
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string_view text(reinterpret_cast<const char*>(data), size);
  check_utf8(text.substr(0, 512));
  const CommandCheck check = check_command(text);
  if (check.kind == CommandCheck::Kind::kInvalid) {
    if (check.error.empty()) std::abort();
    check_error_event(check.error, nullptr);
    return 0;
  }
  if (!check.message.is_object() || !check.message.at("type").is_string() || check.type != check.message.at("type")) {
    std::abort();
  }
  check_utf8(check.type);
  if (check.kind == CommandCheck::Kind::kUnknown) {
    if (check.error.empty()) std::abort();
    check_error_event(check.error, check.type);
    // the session's own message for a type it does not know
    check_error_event("unknown command '" + check.type + "'", check.type);
    return 0;
  }
  const auto& m = check.message;
  const std::string& type = check.type;
  if (check.kind == CommandCheck::Kind::kPing) {
    (void)check_json_text({{"type", "pong"}, {"t", m.value("t", json(nullptr))}, {"server_ms", 1.0}});
  }
  if (check.kind == CommandCheck::Kind::kHello) check_hello(m, type);
  try {
    (void)number_or(m, "t", 0.0);
  } catch (const tra::sim::InputError& e) {
    check_error_event(e.what(), type);
  }
  try {
    const std::uint64_t seed = whole_number_or(m, "seed", 1);
    if (seed > 9000000000000000ULL) std::abort();
  } catch (const tra::sim::InputError& e) {
    check_error_event(e.what(), type);
  }
  check_session_messages(m, type);
  try {
    constexpr double kTranslation = 0.05, kRotation = 0.25;
    const TeleopCommand command = parse_teleop(m, kTranslation, kRotation, 7);
    for (int i = 0; i < 7; ++i) {
      if (!std::isfinite(command.action[i])) std::abort();
    }
    for (int i = 0; i < 3; ++i) {
      if (std::abs(command.action[i]) > kTranslation) std::abort();
    }
    for (int i = 3; i < 6; ++i) {
      if (std::abs(command.action[i]) > kRotation) std::abort();
    }
    if (command.action[6] < 0 || command.action[6] > 1 || command.seq < 0) std::abort();
    if (command.seq > 9000000000000000LL) std::abort();
  } catch (const tra::sim::InputError& e) {
    check_error_event(e.what(), type);
  }
  return 0;
}
