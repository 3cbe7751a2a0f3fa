#pragma once

#include <filesystem>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "policy/config.h"

namespace tra::policy {

/// The format a checkpoint's metadata names. 2: yaw features in state observations and bounded
/// normalisation; a checkpoint of format 1 is refused rather than fed features it never saw.
inline constexpr const char* kCheckpointFormat = "tra-policy/2";

/// What a checkpoint says of itself: everything but the weights.
struct CheckpointInfo {
  std::string id;  ///< the file's stem, e.g. "tra-drawer"; a policy drives as "policy:<id>"
  std::filesystem::path path;
  TrainConfig config;
  std::string scene;
  int observation_size = 0;
  int frame_size = 0;  ///< pixels mode: the side of the recorded frames it learnt from
  std::vector<std::string> vocabulary;  ///< words from id 2 (Vocabulary::words)
  std::vector<std::string> tasks;       ///< task ids of its training data
  std::string data_fingerprint;         ///< Dataset::fingerprint of its training data
  int episodes = 0;
  long long data_steps = 0;
  long long step = 0;  ///< training steps done
  std::string created_at;
};

void to_json(nlohmann::json& j, const CheckpointInfo& info);

/// Reads a checkpoint's metadata without its weights. Throws std::invalid_argument naming the
/// file and what is wrong: missing, truncated or not a checkpoint, another format.
CheckpointInfo read_checkpoint_info(const std::filesystem::path& path);

}  // namespace tra::policy
