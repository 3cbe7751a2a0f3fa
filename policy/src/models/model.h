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

/// The policy and its encoders. The head reads [state code, z] and returns a normalised action
/// (six z-scored motion components and the gripper as -1 closed / +1 open):
///   tra, grif, awr: state code phi(s), z = psi(goal) or xi(l), all in R^latent;
///   gcbc: state code = the normalised observation, z = the normalised goal observation;
///   lcbc: state code = the normalised observation, z = xi(l).
/// Normalisation statistics are buffers, saved with the weights.
class PolicyModelImpl : public torch::nn::Module {
 public:
  PolicyModelImpl(const TrainConfig& config, int observation_size, std::int64_t vocabulary);

  torch::Tensor normalise(const torch::Tensor& observation) const;
  /// Normalised actions [B, 7] from raw ones: motion z-scored, gripper binarised to -1 / +1.
  torch::Tensor normalise_action(const torch::Tensor& action) const;
  /// Raw actions from the head's output: motion de-normalised, gripper 0 or 1.
  torch::Tensor denormalise_action(const torch::Tensor& normalised) const;

  /// The state code of normalised observations.
  torch::Tensor encode_state(const torch::Tensor& observation);
  /// The conditioning of normalised goal (or future) observations; gcbc: the observation.
  torch::Tensor encode_goal(const torch::Tensor& observation);
  /// xi(l) of padded token ids.
  torch::Tensor encode_instruction(const torch::Tensor& tokens);
  /// The head's normalised action for a state code and a conditioning.
  torch::Tensor act(const torch::Tensor& state_code, const torch::Tensor& z);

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
  InstructionEncoder xi_{nullptr};
  torch::Tensor log_temporal_scale_, log_task_scale_;
  torch::Tensor observation_mean_, observation_std_, action_mean_, action_std_;
};
TORCH_MODULE(PolicyModel);

}  // namespace tra::policy
