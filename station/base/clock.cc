#include "base/clock.h"

#include <algorithm>
#include <cmath>
#include <cstdio>

#include "sim/episodes/episode_file.h"

namespace tra::station {

std::string utc_now_iso8601() { return sim::format_utc_timestamp(std::chrono::system_clock::now()); }

std::string format_duration(double seconds) {
  const long long total = std::llround(std::max(0.0, seconds));
  char text[32];
  if (total >= 3600) {
    std::snprintf(text, sizeof text, "%lld:%02lld:%02lld", total / 3600, total / 60 % 60,
                  total % 60);
  } else {
    std::snprintf(text, sizeof text, "%lld:%02lld", total / 60, total % 60);
  }
  return text;
}

}  // namespace tra::station
