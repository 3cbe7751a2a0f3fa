#pragma once

#include <optional>
#include <string>

#include "sim/episodes/episode_file.h"

namespace tra::station {

/// What re-simulating a recorded episode found.
struct ReplayReport {
  /// Actions applied.
  int steps = 0;
  /// States compared with the recording (steps + 1 when everything matched).
  int states_compared = 0;
  /// The first state (0..T; state t follows action t - 1) that differs from the recording bit
  /// for bit, if any.
  std::optional<int> first_mismatch;
  /// At the first mismatching state: how many values differ, the largest absolute difference
  /// (infinite where a value is not finite or the sizes differ) and the index of its value.
  int values_differing = 0;
  double largest_difference = 0.0;
  int largest_difference_index = -1;
  /// A SimulationError raised by a replayed step.
  std::optional<std::string> error;

  bool matches() const { return !first_mismatch && !error; }
};

/// Re-simulates `record` on this build: a World of its scene at its control rate, reset with its
/// seed and then restored to its first state, steps through its actions and compares every state
/// with the recorded one bit for bit, stopping at the first difference. Throws sim::InputError
/// for an unknown scene or states that do not fit the scene's model.
ReplayReport replay_episode(const sim::EpisodeRecord& record);

}  // namespace tra::station
