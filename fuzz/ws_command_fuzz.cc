// One WebSocket text message, as a client could send it: the server's sorting of it, then the
// session's checks of the fields every command shares and of a teleop command. Aborts (a
// finding) where a check lets through what it promises to refuse: a non-finite or out-of-limit
// action, a gripper outside [0, 1].

#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <string_view>

#include "sim/error.h"
#include "ws_command.h"

using namespace tra::station;

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string_view text(reinterpret_cast<const char*>(data), size);
  const CommandCheck check = check_command(text);
  if (check.kind == CommandCheck::Kind::kInvalid || !check.message.is_object()) return 0;
  const auto& m = check.message;
  try {
    (void)number_or(m, "t", 0.0);
    (void)string_or(m, "driver", "");
    (void)whole_number_or(m, "seed", 1);
  } catch (const tra::sim::InputError&) {
  }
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
  } catch (const tra::sim::InputError&) {
  }
  return 0;
}
