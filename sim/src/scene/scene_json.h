#pragma once

#include <string>

#include <nlohmann/json.hpp>

#include "sim/scene/scene.h"

namespace tra::sim {

/// Parses {"x": [lo, hi], "y": [lo, hi], "yaw": [lo, hi]}; keys absent from `start` come from
/// `fallback`, or are required when it is null. Throws InputError naming `context`.
StartRanges parse_start_ranges(const nlohmann::json& start, const std::string& context,
                               const StartRanges* fallback);

}  // namespace tra::sim
