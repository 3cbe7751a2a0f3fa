#pragma once

#include <torch/torch.h>

#include "models/model.h"

namespace tra::policy {

/// A batch as tensors: observations as the model reads them, actions normalised (PolicyModel).
struct TensorBatch {
  Observations observations, next_observations, futures, goals;  ///< next: awr only
  torch::Tensor actions;                                          ///< [K, 7]
  torch::Tensor tokens;                                           ///< [K, L] int64, 0-padded
  torch::Tensor episodes, tasks;                                  ///< [K] int64
};

/// The terms of one method's loss on a batch (undefined where the method has none).
struct LossTerms {
  torch::Tensor total;
  torch::Tensor bc_language, bc_goal;        ///< 0.5 x squared error, summed over dims
  torch::Tensor nce_temporal, nce_task;
  torch::Tensor accuracy_temporal, accuracy_task;
  torch::Tensor awr_weight;                  ///< mean advantage weight (awr)
};

/// The loss of `model`'s method (METHOD.md):
///   tra  = BC(xi(l)) + BC(psi(s+)) + alpha NCE(phi(s), psi(s+)) + alpha_task NCE(psi(g), xi(l))
///   grif = tra without the temporal NCE
///   gcbc = BC on [s, s+] (features), lcbc = BC on [s, xi(l)]
///   awr  = tra's terms with both BC terms conditioned on the final goal (psi(g), xi(l)) and
///          weighted by min(exp(A / beta), max), A = l(s_t) - l(s_t+1) for l the temporal
///          NCE row loss of phi(.) against psi(g) (how much closer the step brings g).
/// The task term masks pairs of one task (same instruction, false negatives); the temporal term
/// keeps an episode's other times as negatives.
LossTerms method_loss(PolicyModel& model, const TensorBatch& batch);

}  // namespace tra::policy
