#pragma once
// `station bench --policy`: the C++ trainer's samples/s against the same network in Debian's
// python3-torch (policy/bench/reference_train.py, the benchmark's reference side only), and a
// loaded policy's latency per control step, for state and pixels.

#include <filesystem>
#include <nlohmann/json.hpp>
#include <string>

namespace tra::station {

struct PolicyBenchOptions {
  std::string scene = "semantic_generalization";  ///< observation size, vocabulary, the world
  int batch = 128;
  int threads = 2;            ///< torch intra-op threads on both sides
  int image_size = 64;        ///< pixels mode
  int rounds = 3;             ///< C++, Python, C++, Python, ... this many of each, per mode
  int warmup_steps = 3;       ///< untimed training steps of each round
  int steps = 20;             ///< timed training steps of each round
  int inference_steps = 100;  ///< timed control steps per inference measurement; 0: none
  /// The reference script (TRA_POLICY_REFERENCE, set by CMake) and its interpreter.
  std::filesystem::path reference;
  std::filesystem::path python = "/usr/bin/python3";
};

/// Runs both modes' training rounds side by side and the inference latencies; returns the
/// report. The Python side, where it cannot run, is the string "unavailable: <why>" and the C++
/// numbers are reported all the same. A parameter-count or loss mismatch between the two sides
/// is reported in the JSON ("parameters_match": false, with the differing tensors).
nlohmann::ordered_json bench_policy(const PolicyBenchOptions& options);

/// The reference script CMake points at (policy/bench/reference_train.py in the source tree).
std::filesystem::path default_policy_reference();

}  // namespace tra::station
