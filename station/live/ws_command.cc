#include "live/ws_command.h"

#include <algorithm>
#include <cmath>
#include <set>

#include "base/utf8.h"
#include "sim/base/error.h"

namespace tra::station {

using nlohmann::json;

CommandCheck check_command(std::string_view text) {
  CommandCheck check;
  check.message = json::parse(text, nullptr, false);
  if (check.message.is_discarded()) {
    check.error = "malformed JSON: " + utf8_excerpt(text, 80);
    return check;
  }
  if (!check.message.is_object() || !check.message.contains("type") || !check.message["type"].is_string()) {
    check.error = "a command is a JSON object with a string 'type'";
    return check;
  }
  check.type = check.message["type"];
  static const std::set<std::string, std::less<>> control_commands = {
      "take_control", "release_control", "reset", "teleop", "start", "stop",
      "save_demo", "discard_demo", "rerecord_demo"};
  if (check.type == "ping") {
    check.kind = CommandCheck::Kind::kPing;
  } else if (check.type == "hello") {
    check.kind = CommandCheck::Kind::kHello;
  } else if (control_commands.count(check.type)) {
    check.kind = CommandCheck::Kind::kControl;
  } else {
    check.kind = CommandCheck::Kind::kUnknown;
    check.error = "unknown command " + quoted_text(check.type);
  }
  return check;
}

double number_or(const json& message, const char* key, double fallback) {
  const auto it = message.find(key);
  if (it == message.end() || it->is_null()) return fallback;
  if (!it->is_number()) throw sim::InputError(std::string("'") + key + "' must be a number");
  return it->get<double>();
}

std::string string_or(const json& message, const char* key, const std::string& fallback) {
  const auto it = message.find(key);
  if (it == message.end() || it->is_null()) return fallback;
  if (!it->is_string()) throw sim::InputError(std::string("'") + key + "' must be a string");
  return it->get<std::string>();
}

std::uint64_t whole_number_or(const json& message, const char* key, std::uint64_t fallback) {
  const double value = number_or(message, key, static_cast<double>(fallback));
  // checked before the cast, which is undefined outside the target's range
  if (!(value >= 0 && value <= 9.0e15) || value != std::floor(value)) {
    throw sim::InputError(std::string("'") + key + "' must be a whole number in [0, 9e15]");
  }
  return static_cast<std::uint64_t>(value);
}

TeleopCommand parse_teleop(const json& message, double max_translation_m, double max_rotation_rad,
                           std::int64_t next_seq) {
  const auto action = message.find("action");
  if (action == message.end() || !action->is_array() || action->size() != 7) {
    throw sim::InputError("'action' must be an array of 7 numbers");
  }
  TeleopCommand command;
  for (std::size_t i = 0; i < 7; ++i) {
    if (!(*action)[i].is_number()) {
      throw sim::InputError("action[" + std::to_string(i) + "] must be a number");
    }
    command.action[i] = (*action)[i].get<double>();
  }
  auto& a = command.action;
  for (int i = 0; i < 3; ++i) a[i] = std::clamp(a[i], -max_translation_m, max_translation_m);
  for (int i = 3; i < 6; ++i) a[i] = std::clamp(a[i], -max_rotation_rad, max_rotation_rad);
  if (!(a[6] >= 0.0 && a[6] <= 1.0)) throw sim::InputError("action[6] (gripper) must be in [0, 1]");
  command.seq = static_cast<std::int64_t>(
      whole_number_or(message, "seq", static_cast<std::uint64_t>(std::max<std::int64_t>(next_seq, 0))));
  return command;
}

}  // namespace tra::station
