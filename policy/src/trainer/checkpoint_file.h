#pragma once
// Writing and reading checkpoint files (torch; private to policy/).

#include <filesystem>
#include <optional>

#include <torch/torch.h>

#include "models/model.h"
#include "policy/checkpoint.h"

namespace tra::policy {

/// Writes weights and metadata to `path` and (optionally) the optimiser's state beside it
/// (optimizer_state_path), each through a temporary file renamed onto it: `path` is either the
/// old checkpoint or the new one.
void save_checkpoint(const std::filesystem::path& path, PolicyModel& model,
                     const CheckpointInfo& info, torch::optim::Optimizer* optimizer = nullptr);

/// Where the optimiser's state of a checkpoint lives: `<checkpoint>.optimizer`.
std::filesystem::path optimizer_state_path(const std::filesystem::path& checkpoint);

/// A checkpoint's model (in eval mode) with its metadata.
struct LoadedCheckpoint {
  CheckpointInfo info;
  PolicyModel model{nullptr};
};

/// Loads a checkpoint's metadata and a model of its shape with its weights. Throws
/// std::invalid_argument naming the file and the problem.
LoadedCheckpoint load_checkpoint(const std::filesystem::path& path);

/// Loads a checkpoint's weights into `model` (built to its shape) and, when given and saved,
/// the optimiser's state.
void load_weights(const std::filesystem::path& path, PolicyModel& model,
                  torch::optim::Optimizer* optimizer);

}  // namespace tra::policy
