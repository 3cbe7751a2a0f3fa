// The body a remote policy server answers the station with (docs/api.md, "Remote policies"), any
// bytes: parsed as remote_policy.cc parses it, then read as an action (action_of_answer) as an
// OpenVLA /act answer (A or {"action": A}) and as an Octo /query answer ({"action": A}, the
// parsed value nested), and as numbers (numbers_of) and an image (image_of_numpy) itself and in
// its "action", "image" and "goal.image" members, A a list of numbers or a json_numpy array. Every
// error the station records (the not-JSON and HTTP-status excerpts, each std::invalid_argument
// as "remote policy ... answered ...") is serialised as an error event (json_text).
// Aborts (a finding) where an action it accepts has a component that is not finite or a gripper
// outside [0, 1], an accepted image or array breaks its promises (numpy_checks.h: the size of
// its shape, the image round trip), or a message is not valid UTF-8 or does not parse back as
// JSON (fuzz_checks.h).

#include <array>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <stdexcept>
#include <string>
#include <string_view>

#include "base/utf8.h"
#include "fuzz_checks.h"
#include "numpy_checks.h"
#include "policies/remote_protocol.h"

using namespace tra::station;
using nlohmann::json;
using tra::fuzz::check_error_event;

namespace {

const std::string kWhere = "remote policy 'fuzz' (http://127.0.0.1:8000)";

void check_action(const json& answer) {
  try {
    const std::array<double, 7> action = action_of_answer(answer);
    for (const double a : action) {
      if (!std::isfinite(a)) std::abort();
    }
    if (!(action[6] >= 0.0 && action[6] <= 1.0)) std::abort();
    (void)tra::fuzz::check_json_text({{"type", "status"}, {"action", action}});
  } catch (const std::invalid_argument& e) {
    check_error_event(kWhere + " answered " + e.what(), nullptr);
  }
}

void check_arrays(const json& value) {
  try {
    (void)tra::fuzz::checked_numbers(value);
  } catch (const std::invalid_argument& e) {
    check_error_event(e.what(), nullptr);
  }
  try {
    (void)tra::fuzz::checked_image(value);
  } catch (const std::invalid_argument& e) {
    check_error_event(e.what(), nullptr);
  }
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string body(reinterpret_cast<const char*>(data), size);
  // what remote_policy.cc records of an answer it does not read: an excerpt of the body
  check_error_event("HTTP 500: " + utf8_excerpt(body, 200), nullptr);
  const json answer = json::parse(body, nullptr, false);
  if (answer.is_discarded()) {
    check_error_event(kWhere + " answered /act with what is not JSON: " + utf8_excerpt(body, 200), nullptr);
    return 0;
  }
  check_action(answer);                     // OpenVLA: A or {"action": A}
  check_action(json{{"action", answer}});   // Octo: {"action": A}
  check_arrays(answer);
  if (answer.is_object()) {
    for (const char* key : {"action", "image"}) {
      if (answer.contains(key)) check_arrays(answer[key]);
    }
    if (answer.contains("goal") && answer["goal"].is_object() && answer["goal"].contains("image")) {
      check_arrays(answer["goal"]["image"]);
    }
  }
  return 0;
}
