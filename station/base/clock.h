#pragma once

#include <chrono>
#include <cstdint>
#include <string>

namespace tra::station {

/// Milliseconds since the Unix epoch on the system clock: comparable across processes on one
/// machine, for latency stamps in frames and events.
inline std::int64_t wall_clock_ms() {
  return std::chrono::duration_cast<std::chrono::milliseconds>(
             std::chrono::system_clock::now().time_since_epoch())
      .count();
}

/// The current UTC time as ISO 8601 with milliseconds, e.g. "2026-12-13T06:15:00.123Z".
std::string utc_now_iso8601();

/// A duration for a progress line, rounded to seconds: "1:05", or "2:03:04" from an hour on.
std::string format_duration(double seconds);

}  // namespace tra::station
