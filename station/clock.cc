#include "clock.h"

#include "sim/episode_file.h"

namespace tra::station {

std::string utc_now_iso8601() { return sim::format_utc_timestamp(std::chrono::system_clock::now()); }

}  // namespace tra::station
