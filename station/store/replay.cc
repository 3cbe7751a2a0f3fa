#include "store/replay.h"

#include <algorithm>
#include <bit>
#include <cmath>
#include <limits>

#include "sim/base/error.h"
#include "sim/physics/world.h"
#include "sim/scene/scene.h"

namespace tra::station {
namespace {

// fills the report's difference fields; false when `replayed` equals `recorded` bit for bit
bool differs(const sim::WorldState& replayed, const sim::WorldState& recorded,
             ReplayReport& report) {
  const auto& a = replayed.values;
  const auto& b = recorded.values;
  if (a.size() != b.size()) {
    report.values_differing = static_cast<int>(std::max(a.size(), b.size()));
    report.largest_difference = std::numeric_limits<double>::infinity();
    return true;
  }
  report.values_differing = 0;
  report.largest_difference = 0.0;
  report.largest_difference_index = -1;
  for (std::size_t i = 0; i < a.size(); ++i) {
    if (std::bit_cast<std::uint64_t>(a[i]) == std::bit_cast<std::uint64_t>(b[i])) continue;
    ++report.values_differing;
    const double difference = std::isfinite(a[i]) && std::isfinite(b[i])
                                  ? std::fabs(a[i] - b[i])
                                  : std::numeric_limits<double>::infinity();
    if (report.largest_difference_index < 0 || difference > report.largest_difference) {
      report.largest_difference = difference;
      report.largest_difference_index = static_cast<int>(i);
    }
  }
  return report.values_differing > 0;
}

}  // namespace

ReplayReport replay_episode(const sim::EpisodeRecord& record) {
  sim::validate_episode_record(record);
  const sim::EpisodeSummary& s = record.summary;
  sim::WorldOptions options;
  options.control_hz = s.control_hz;
  options.physics = sim::parse_physics(s.physics);
  sim::World world(sim::load_scene(s.scene), options);
  world.reset(s.seed);
  world.restore_state(record.states.front());

  ReplayReport report;
  for (std::size_t t = 0; t < record.states.size(); ++t) {
    if (t > 0) {
      try {
        world.step(record.actions[t - 1]);
      } catch (const sim::SimulationError& e) {
        report.error = e.what();
        return report;
      }
      ++report.steps;
    }
    ++report.states_compared;
    if (differs(world.save_state(), record.states[t], report)) {
      report.first_mismatch = static_cast<int>(t);
      return report;
    }
  }
  return report;
}

}  // namespace tra::station
