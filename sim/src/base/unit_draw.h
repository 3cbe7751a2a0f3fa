#pragma once

#include <random>

namespace tra::sim {

// uniform in [0, 1) from the top 53 bits of one draw: the same on every platform, unlike
// <random>'s distributions, so a seed gives the same episode everywhere
inline double unit_draw(std::mt19937_64& rng) {
  return static_cast<double>(rng() >> 11) * 0x1.0p-53;
}

}  // namespace tra::sim
