#pragma once
// What a WebSocket client's text message says, read before any state changes: the server's
// first look (JSON object with a string type; which kind of command) and the session's reading
// of the fields the station checks alike for every command. Free of the simulation, so that the
// fuzzer (fuzz/) builds it alone.

#include <array>
#include <cstdint>
#include <optional>
#include <string>
#include <string_view>

#include <nlohmann/json.hpp>

namespace tra::station {

/// A message as the server sorts it.
struct CommandCheck {
  enum class Kind {
    kInvalid,  ///< not JSON, or not an object with a string "type": `error` says which
    kPing,
    kHello,
    kControl,  ///< one of the commands that need the control lock (docs/api.md)
    kUnknown,  ///< a type no command has: `error` names it
  } kind = Kind::kInvalid;
  std::string type;
  nlohmann::json message;
  std::string error;
};
CommandCheck check_command(std::string_view text);

/// A field that is absent or null gives `fallback`; one of another type throws sim::InputError
/// naming it.
double number_or(const nlohmann::json& message, const char* key, double fallback);
std::string string_or(const nlohmann::json& message, const char* key, const std::string& fallback);

/// A whole-number field in [0, 9e15] (`fallback` when absent), so that it converts exactly;
/// throws sim::InputError naming it otherwise.
std::uint64_t whole_number_or(const nlohmann::json& message, const char* key, std::uint64_t fallback);

/// A teleop command's 7-number action with its translation and rotation clamped to the limits,
/// the gripper in [0, 1], and its seq (`next_seq` when absent); throws sim::InputError naming
/// the first bad field.
struct TeleopCommand {
  std::array<double, 7> action{};
  std::int64_t seq = 0;
};
TeleopCommand parse_teleop(const nlohmann::json& message, double max_translation_m,
                           double max_rotation_rad, std::int64_t next_seq);

}  // namespace tra::station
