#pragma once

#include <cstdint>
#include <string>

#include <nlohmann/json.hpp>

#include "policy/observation.h"

namespace tra::policy {

/// The learning methods of one trainer (METHOD.md):
///   tra  BC on language and on near futures + temporal NCE phi(s) <-> psi(s+) + task NCE
///        psi(g) <-> xi(l);
///   grif tra without the temporal term;
///   gcbc the goal observation concatenated to the observation (early fusion), no alignment;
///   lcbc the instruction's embedding concatenated to the observation, no alignment;
///   awr  tra's losses with BC weighted by exp(A / beta), A the contrastive surrogate advantage.
enum class Method { kTra, kGrif, kGcbc, kLcbc, kAwr };

std::string to_string(Method method);
/// Parses "tra", "grif", "gcbc", "lcbc" or "awr"; throws std::invalid_argument otherwise.
Method parse_method(const std::string& text);
/// Whether the method can be conditioned on language / on a goal.
bool takes_language(Method method);
bool takes_goals(Method method);

/// Everything that decides a training run; stored in its checkpoints. Defaults are the paper's
/// where it gives one.
struct TrainConfig {
  Method method = Method::kTra;
  ObservationMode mode = ObservationMode::kState;
  /// pixels mode: the side the recorded over_shoulder frames are averaged down to (a divisor
  /// of the recorded size and a multiple of 16, the image encoder's stride)
  int image_size = 64;
  int latent = 64;            ///< d, the representation size
  int hidden = 256;           ///< width of every hidden layer
  int encoder_layers = 2;     ///< hidden layers of phi and psi
  int head_layers = 3;        ///< hidden layers of the policy head
  int word_embedding = 64;    ///< xi's word vectors
  /// The head reads the observation's own features beside the state code phi(s), so the
  /// precision a grasp needs does not have to pass through the aligned representation.
  bool head_features = false;
  /// z also scales and shifts every hidden layer of the head (FiLM), so the conditioning
  /// selects what the head does instead of being one input among many.
  bool film = false;
  /// tra, grif, awr: the head also reads z - psi(s), the conditioning less the goal encoder's
  /// code of the current state, so that what is left to do of a goal is an input of its own
  /// rather than something the head must work out from z and phi(s).
  bool head_remaining = false;
  double alpha = 1.0;         ///< weight of the temporal NCE
  double alpha_task = 1.0;    ///< weight of the task NCE
  double gamma = 0.95;        ///< future offset k ~ Geom(1 - gamma)
  double temperature = 0.07;  ///< initial temperature of the learned NCE scale
  double awr_beta = 1.0;
  double awr_max_weight = 20.0;
  /// Decoupled weight decay (AdamW) when above 0; plain Adam, as the paper trains, at 0.
  double weight_decay = 0.0;
  /// State mode: the standard deviation of Gaussian noise added to every normalised
  /// observation value in training (phi's, psi's and the goals' inputs alike); 0 adds none.
  double state_noise = 0.0;
  int batch = 128;
  int per_episode = 2;  ///< batch elements drawn from one episode (SamplerOptions)
  /// The share of batch rows stitched from two demonstrations where one ends as the other
  /// starts (Dataset::stitch, SamplerOptions::stitch); 0: plain single-step pairs.
  double stitch = 0.0;
  double learning_rate = 3e-4;
  int warmup_steps = 2000;  ///< linear warm-up of the learning rate
  /// After warm-up: "constant" (the paper's) or "cosine" (decays to 0 at `steps`, so that the
  /// last checkpoint is not one noisy step of a constant-rate walk).
  std::string lr_schedule = "constant";
  long long steps = 10000;
  int threads = 2;          ///< torch intra-op threads
  std::uint64_t seed = 0;
  int checkpoint_every = 1000;
  int log_every = 50;
};

void to_json(nlohmann::json& j, const TrainConfig& c);
/// Reads every field present (absent ones keep their defaults); throws std::invalid_argument
/// naming a field of the wrong type or value.
void from_json(const nlohmann::json& j, TrainConfig& c);

}  // namespace tra::policy
