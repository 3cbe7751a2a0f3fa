#pragma once

// The start the scripted expert stages for an episode of `task` from `seed`
// (EpisodeOptions::staged_by_expert), then one step of the task's own expert.

#include "sim/episodes/episode.h"
#include "sim/tasks/expert.h"

namespace tra::sim::test {

inline EpisodeResult run_expert_staged_start(World& world, const Task& task, std::uint64_t seed) {
  EpisodeOptions options;
  options.staged_by_expert = true;
  options.step_limit = 1;
  ScriptedExpert expert(task.expert);
  return run_episode(world, task, expert, seed, options);
}

}  // namespace tra::sim::test
