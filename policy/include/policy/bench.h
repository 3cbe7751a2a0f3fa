#pragma once
// Timings of the policy networks for `station bench --policy`: training steps on a fixed
// synthetic batch, and a loaded policy's act() per control step. No torch in this header.

#include <cstdint>
#include <filesystem>
#include <map>
#include <string>
#include <vector>

#include "policy/config.h"

namespace tra::policy {

/// What to time in bench_training().
struct TrainingBenchOptions {
  /// The network, method, batch and torch threads (only method, mode, image_size, the layer
  /// sizes, temperature, alpha, alpha_task, learning_rate, batch, per_episode and threads are
  /// read).
  TrainConfig config;
  int observation_size = 0;     ///< values per observation vector (7, the proprio, in pixels mode)
  std::int64_t vocabulary = 0;  ///< token ids, the two reserved ones included (Vocabulary::size)
  int instruction_length = 8;   ///< tokens per synthetic instruction, padding included
  int tasks = 8;                ///< distinct task labels in the batch (same-task pairs are masked)
  int warmup_steps = 3;         ///< untimed steps first
  int steps = 20;               ///< timed steps
  std::uint64_t seed = 0;
};

/// Training throughput of one run of bench_training().
struct TrainingBenchResult {
  double samples_per_s = 0;     ///< batch x steps / the steps' wall time
  std::vector<double> step_ms;  ///< each timed step's wall time, ms
  long long parameters = 0;     ///< trainable values of the network
  /// Every trainable tensor by its module path ("phi.net.0.weight") and shape.
  std::map<std::string, std::vector<std::int64_t>> parameter_shapes;
  double first_loss = 0;  ///< the loss of the first warm-up step (a sanity value)
};

/// Times what one step of train() does, without the sampler: observe (and, in pixels mode,
/// augment) the four observation sets of a fixed synthetic batch of the right shapes (vectors,
/// [B, S, S, 3] uint8 images, actions, 0-padded tokens, episode and task labels), the method's
/// loss, backward and an Adam step of a fresh PolicyModel. Sets torch's intra-op threads to
/// config.threads. Throws std::invalid_argument for sizes it cannot build.
TrainingBenchResult bench_training(const TrainingBenchOptions& options);

/// The method's loss terms on a fixed, un-augmented synthetic batch (from `options.seed`) with
/// a fresh network's initial weights, both written to `file` in torch's pickle format
/// (torch.load reads it: {"parameters": {name: tensor}, "batch": {...}, "loss": {term: value}})
/// so that a reference implementation can compute the same loss on the same numbers. Returns
/// the terms (total, bc_language, bc_goal, nce_temporal, nce_task, those the method has).
std::map<std::string, double> write_loss_check(const TrainingBenchOptions& options,
                                               const std::filesystem::path& file);

/// What to time in bench_inference().
struct InferenceBenchOptions {
  /// The network (method, mode, image_size, layer sizes) of an untrained checkpoint.
  TrainConfig config;
  std::string scene;               ///< the scene its checkpoint says it was trained on
  std::vector<std::string> words;  ///< its vocabulary (Vocabulary::words)
  std::string instruction;         ///< it is conditioned on this
  int frame_size = 128;            ///< pixels mode: the over_shoulder frame side it renders
  int threads = 2;                 ///< torch intra-op threads while acting
  int warmup_steps = 5;
  int steps = 50;  ///< timed control steps
  /// Where the untrained checkpoint is written (and removed afterwards).
  std::filesystem::path checkpoint;
};

/// Latency of one control step's decision, ms.
struct LatencyMs {
  double median = 0, p90 = 0;
};

/// Inference latency of one run of bench_inference().
struct InferenceBenchResult {
  /// Policy::act(world) on a real sim::World stepped by its actions: observation (in pixels
  /// mode rendering over_shoulder at frame_size and averaging down), network, action.
  LatencyMs act;
  /// The network alone on one prepared observation: observe, phi(s), the head, de-normalising.
  LatencyMs network;
  /// Pixels mode: rendering the frame and averaging it down alone (zero in state mode).
  LatencyMs render;
  long long parameters = 0;
};

/// Saves an untrained network of `options.config` as a checkpoint of `options.scene` (pixels:
/// 7 proprio values and frame_size frames), loads it with Policy::load, conditions it on the
/// instruction and times act() over control steps of a world of the scene, reset every 20
/// steps; then the network and rendering alone. Throws std::invalid_argument as Policy::load
/// does (a pixels policy that cannot render, say).
InferenceBenchResult bench_inference(const InferenceBenchOptions& options);

}  // namespace tra::policy
