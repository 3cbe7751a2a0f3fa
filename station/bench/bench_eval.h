#pragma once
// `station bench --eval`: how many evaluation episodes an hour `station eval` runs on this
// machine, in state and pixels mode, on a rigid scene (drawer) and a cloth one
// (task_generalization's towels and cloth), timed as a researcher runs it: worker processes,
// recording included.

#include <filesystem>
#include <nlohmann/json.hpp>

namespace tra::station {

struct EvalBenchOptions {
  /// This station binary (the benchmark runs its demos, train and eval commands).
  std::filesystem::path station;
  int seeds = 10;   ///< per task
  int workers = 2;  ///< `station eval --workers`
};

/// Makes a tiny checkpoint per scene and mode (two demos a task, a few training steps: a policy
/// that rarely succeeds, so its episodes run to the step limit, the slowest case), then times
/// `station eval` on each scene's tasks with language conditioning: state with each --video
/// (none, policy and hq, the video a person scores from) and pixels with --video policy (its
/// frames are rendered anyway). Reports episodes per hour, control steps per second and the mean
/// episode length of each, with the target of 1000 episodes an hour for a rigid scene in state
/// mode. Throws std::runtime_error naming the command that failed, with its output.
nlohmann::ordered_json bench_eval(const EvalBenchOptions& options);

}  // namespace tra::station
