#pragma once

// Comparing two evaluation runs episode by episode, for the tests of workers, shards and Slurm.

#include <map>

#include <gtest/gtest.h>

#include "eval/runner.h"

namespace tra::station {

/// Expects `got` to hold exactly the plan indices of `expected`, each with its outcome: success,
/// steps and partial success.
inline void expect_same_outcomes(const std::map<int, eval::EpisodeRow>& got,
                                 const std::map<int, eval::EpisodeRow>& expected) {
  ASSERT_EQ(got.size(), expected.size());
  for (const auto& [index, row] : expected) {
    ASSERT_EQ(got.count(index), 1u) << index;
    EXPECT_EQ(got.at(index).success, row.success) << index;
    EXPECT_EQ(got.at(index).steps, row.steps) << index;
    EXPECT_EQ(got.at(index).partial, row.partial) << index;
  }
}

}  // namespace tra::station
