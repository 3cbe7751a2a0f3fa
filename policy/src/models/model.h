#pragma once
// The networks of every method (torch; private to policy/).

#include <torch/torch.h>

#include "policy/config.h"

namespace tra::policy {

/// Linear layers with layer norm and ReLU between them; no activation after the last.
class MlpImpl : public torch::nn::Module {
 public:
  MlpImpl(int in, int hidden, int hidden_layers, int out);
  torch::Tensor forward(const torch::Tensor& x);

 private:
  torch::nn::Sequential net_;
};
TORCH_MODULE(Mlp);

/// An MLP whose hidden layers a conditioning vector scales and shifts (FiLM, Perez et al.
/// 2018): h <- LN(W h) * (1 + gamma_l(c)) + beta_l(c), then ReLU; no activation after the last
/// layer. gamma and beta start at zero, so it starts as the plain MLP on the same input.
class FilmMlpImpl : public torch::nn::Module {
 public:
  FilmMlpImpl(int in, int conditioning, int hidden, int hidden_layers, int out);
  torch::Tensor forward(const torch::Tensor& x, const torch::Tensor& conditioning);

 private:
  torch::nn::ModuleList layers_, norms_, modulations_;
  torch::nn::Linear out_{nullptr};
};
TORCH_MODULE(FilmMlp);

/// The image trunk of a pixels encoder: 3 x 3 convolutions of stride 2 with ReLU, flattened:
/// 8-channel ones while the side is over 64 pixels, then four of 16, 32, 32 and 32 channels.
/// [B, 3, S, S] in, [B, 32 (S' / 16)^2] out, S' the side after the 8-channel layers (S up to
/// 64: S' = S; 128: 64). Narrow, because training runs on two CPU cores: twice these widths
/// cost 3.5x the time per step.
class ImageEncoderImpl : public torch::nn::Module {
 public:
  explicit ImageEncoderImpl(int image_size);
  torch::Tensor forward(const torch::Tensor& images);
  int output_size() const { return output_size_; }

 private:
  torch::nn::Sequential net_;
  int output_size_ = 0;
};
TORCH_MODULE(ImageEncoder);

/// Observations as a model reads them: the normalised vector (the state, or in pixels mode the
/// proprio) and, in pixels mode, images as floats [B, 3, S, S] centred on 0 (undefined in state
/// mode).
struct Observations {
  torch::Tensor vector;
  torch::Tensor images;
};

/// An encoded observation: the state code the temporal NCE aligns (phi(s); the features for
/// gcbc and lcbc) and what the head reads of the state (the code, or with `head_features` the
/// code beside the observation's features); with `head_remaining`, also psi of the observation,
/// which the head subtracts from z.
struct EncodedState {
  torch::Tensor code;
  torch::Tensor head_input;
  torch::Tensor goal_code;  ///< psi(s); undefined without `head_remaining`
};

/// xi: word vectors averaged over the instruction's words, then an MLP.
class InstructionEncoderImpl : public torch::nn::Module {
 public:
  InstructionEncoderImpl(std::int64_t vocabulary, int embedding, int hidden, int out);
  /// tokens [B, L] int64 padded with 0; returns [B, out].
  torch::Tensor forward(const torch::Tensor& tokens);

 private:
  torch::nn::Embedding words_{nullptr};
  Mlp mlp_{nullptr};
};
TORCH_MODULE(InstructionEncoder);

/// The policy and its encoders. The head reads [state code, z] (with `film`, z also modulates
/// its hidden layers; with `head_features`, the observation's features come beside the code;
/// with `head_remaining`, z - psi(s) comes after z)
/// and returns a normalised action
/// (six z-scored motion components and the gripper as -1 closed / +1 open):
///   tra, grif, awr: state code phi(s), z = psi(goal) or xi(l), all in R^latent;
///   gcbc: state code = the observation's features, z = the goal observation's features;
///   lcbc: state code = the observation's features, z = xi(l).
/// An observation's features are its normalised vector in state mode, and in pixels mode an
/// image trunk's output beside the normalised proprio; the observation side (phi) and the goal
/// side (psi) have image trunks of their own.
/// Normalisation statistics are buffers, saved with the weights.
class PolicyModelImpl : public torch::nn::Module {
 public:
  PolicyModelImpl(const TrainConfig& config, int observation_size, std::int64_t vocabulary);

  /// Normalised observation vectors [B, D] of raw ones.
  torch::Tensor normalise(const torch::Tensor& observation) const;
  /// Observations of raw vectors [B, D] and, in pixels mode, raw images [B, S, S, 3] uint8.
  Observations observe(const torch::Tensor& vectors, const torch::Tensor& images = {}) const;
  /// Normalised actions [B, 7] from raw ones: motion z-scored, gripper binarised to -1 / +1.
  torch::Tensor normalise_action(const torch::Tensor& action) const;
  /// Raw actions from the head's output: motion de-normalised, gripper 0 or 1.
  torch::Tensor denormalise_action(const torch::Tensor& normalised) const;

  /// The state code of observations and what the head reads of them.
  EncodedState encode_state(const Observations& observation);
  /// The conditioning of goal (or future) observations; gcbc: their features.
  torch::Tensor encode_goal(const Observations& observation);
  /// xi(l) of padded token ids.
  torch::Tensor encode_instruction(const torch::Tensor& tokens);
  /// The head's normalised action for a state code and a conditioning.
  torch::Tensor act(const EncodedState& state, const torch::Tensor& z);

  /// The scale of the temporal / task NCE logits, exp of a learned log (init 1 / temperature).
  torch::Tensor temporal_scale() const;
  torch::Tensor task_scale() const;

  void set_normalisation(const std::vector<float>& observation_mean,
                         const std::vector<float>& observation_std,
                         const std::vector<float>& action_mean,
                         const std::vector<float>& action_std);

  const TrainConfig& config() const { return config_; }

 private:
  TrainConfig config_;
  Mlp phi_{nullptr}, psi_{nullptr}, head_{nullptr};
  FilmMlp film_head_{nullptr};
  ImageEncoder state_images_{nullptr}, goal_images_{nullptr};  // pixels mode
  InstructionEncoder xi_{nullptr};
  torch::Tensor log_temporal_scale_, log_task_scale_;
  torch::Tensor observation_mean_, observation_std_, action_mean_, action_std_;
};
TORCH_MODULE(PolicyModel);

/// Data augmentation of observations in training, drawn from torch's generator. Pixels mode:
/// DrQ's shift and a colour jitter, each image shifted by up to `shift` pixels (edges
/// repeated), its brightness offset by up to +-0.1 and its contrast scaled by 0.8 to 1.2.
/// State mode: Gaussian noise of standard deviation `state_noise` on every normalised value
/// (none at 0).
Observations augment(const Observations& observations, double state_noise, int shift = 4);

}  // namespace tra::policy
