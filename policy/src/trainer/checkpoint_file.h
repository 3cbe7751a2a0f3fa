#pragma once
// Writing and reading checkpoint files (torch; private to policy/).

#include <filesystem>
#include <optional>
#include <string>
#include <vector>

#include <torch/torch.h>

#include "models/model.h"
#include "policy/checkpoint.h"
#include "policy/dataset.h"

namespace tra::policy {

/// States training demonstrations ended in, kept in a checkpoint as the candidates of waypoint
/// planning (policy/waypoints.h): each row's task and its observation as the model's input
/// takes it, unnormalised. State mode only; none for a pixels checkpoint or one saved before
/// they were kept.
struct EndStates {
  std::vector<std::string> tasks;
  torch::Tensor observations;  ///< [K, observation_size] float; undefined when none are kept
  bool empty() const { return tasks.empty(); }
};

/// Up to `per_task` episodes' last observations of each task, spread over its episodes in the
/// dataset's order (none in pixels mode).
EndStates end_states_of(const Dataset& data, int per_task);

/// Writes weights and metadata to `path` and (optionally) the optimiser's state beside it
/// (optimizer_state_path), each through a temporary file renamed onto it: `path` is either the
/// old checkpoint or the new one.
void save_checkpoint(const std::filesystem::path& path, PolicyModel& model,
                     const CheckpointInfo& info, torch::optim::Optimizer* optimizer = nullptr,
                     const EndStates& end_states = {});

/// Where the optimiser's state of a checkpoint lives: `<checkpoint>.optimizer`.
std::filesystem::path optimizer_state_path(const std::filesystem::path& checkpoint);

/// A checkpoint's model (in eval mode) with its metadata.
struct LoadedCheckpoint {
  CheckpointInfo info;
  PolicyModel model{nullptr};
  EndStates end_states;
};

/// Loads a checkpoint's metadata and a model of its shape with its weights. Throws
/// std::invalid_argument naming the file and the problem.
LoadedCheckpoint load_checkpoint(const std::filesystem::path& path);

/// Loads a checkpoint's weights into `model` (built to its shape) and, when given and saved,
/// the optimiser's state.
void load_weights(const std::filesystem::path& path, PolicyModel& model,
                  torch::optim::Optimizer* optimizer);

}  // namespace tra::policy
