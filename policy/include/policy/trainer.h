#pragma once

#include <filesystem>
#include <functional>
#include <optional>

#include "policy/config.h"
#include "policy/dataset.h"

namespace tra::policy {

/// Where a training run is at, as logged every `log_every` steps. Terms a method lacks are NaN.
struct TrainStatus {
  long long step = 0, steps = 0;
  double loss = 0, bc_language = 0, bc_goal = 0, nce_temporal = 0, nce_task = 0;
  double accuracy_temporal = 0, accuracy_task = 0, awr_weight = 0;
  double learning_rate = 0;
  double samples_per_s = 0;
  double elapsed_s = 0;
  /// the share of the log window's temporal positives that were their episode's last state
  double positives_at_last_state = 0;
};

struct TrainOptions {
  std::filesystem::path checkpoint;  ///< written every checkpoint_every steps and at the end
  /// Continue from `checkpoint` (weights, optimiser, step) when it exists; its configuration
  /// must match but for `steps`. Without it, an existing checkpoint is an error.
  bool resume = false;
  /// JSON lines of TrainStatus, appended to.
  std::optional<std::filesystem::path> metrics;
  std::function<void(const TrainStatus&)> on_log;
};

/// Trains `config.method` on `data` (state mode) and writes the checkpoint. Returns the last
/// status. Throws std::invalid_argument for a config or dataset it cannot train (pixels mode,
/// a resume whose checkpoint disagrees, naming the field).
TrainStatus train(const TrainConfig& config, const Dataset& data, const TrainOptions& options);

/// How a checkpoint does on `data` (e.g. held-out episodes), over batches of `batch` drawn as in
/// training: its BC losses (as in training, without augmentation; the two tell underfitting
/// from overfitting beside the training losses) and how well its representations pick out what
/// belongs together (fractions; chance is about 1 / batch for the temporal term, 1 / tasks for
/// the task term; zero for gcbc and lcbc, which align nothing).
struct HeldOutScores {
  double bc_language = 0;  ///< NaN for a method that takes no instructions
  double bc_goal = 0;      ///< NaN for a method that takes no goals
  double temporal = 0;     ///< phi(s) finds psi(s+) among the batch's futures
  double task = 0;         ///< psi(g) finds its task's instruction among every task's
  int tasks = 0;
};
HeldOutScores held_out_scores(const std::filesystem::path& checkpoint, const Dataset& data,
                              int batch = 64, int batches = 8, std::uint64_t seed = 1);

}  // namespace tra::policy
