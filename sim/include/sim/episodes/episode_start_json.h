#pragma once

// The JSON form of how an episode started (EpisodeSummary::Start), one definition for the
// episode file's `start` attribute, the episode index and the HTTP API:
// {"staged_tasks": [task id...], "staged_by_expert": bool, "random_placement": bool,
//  "arm_started_away": bool, "action_noise_m": number, "from_here": bool}. nlohmann::json finds
// these by argument-dependent lookup.

#include <cmath>

#include <nlohmann/json.hpp>

#include "sim/episodes/episode_file.h"

namespace tra::sim {

inline void to_json(nlohmann::json& j, const EpisodeSummary::Start& start) {
  j = {{"staged_tasks", start.staged_tasks},
       {"staged_by_expert", start.staged_by_expert},
       {"random_placement", start.random_placement},
       {"arm_started_away", start.arm_started_away},
       {"action_noise_m", start.action_noise_m},
       {"from_here", start.from_here}};
}

/// Every key is required but from_here (absent in files recorded before it: false); throws
/// nlohmann::json::exception for a missing or mistyped one, and for a negative or non-finite
/// noise.
inline void from_json(const nlohmann::json& j, EpisodeSummary::Start& start) {
  start.staged_tasks = j.at("staged_tasks").get<std::vector<std::string>>();
  start.staged_by_expert = j.at("staged_by_expert").get<bool>();
  start.random_placement = j.at("random_placement").get<bool>();
  start.arm_started_away = j.at("arm_started_away").get<bool>();
  start.action_noise_m = j.at("action_noise_m").get<double>();
  start.from_here = j.contains("from_here") ? j.at("from_here").get<bool>() : false;
  if (!std::isfinite(start.action_noise_m) || start.action_noise_m < 0.0) {
    throw nlohmann::json::other_error::create(
        501, "action_noise_m must be a finite number >= 0, not " + j.at("action_noise_m").dump(), &j);
  }
}

}  // namespace tra::sim
