#pragma once

#include <torch/torch.h>

namespace tra::policy {

struct InfoNceResult {
  torch::Tensor loss;       ///< scalar
  torch::Tensor row_loss;   ///< [K]: cross-entropy of each row against its diagonal
  torch::Tensor accuracy;   ///< scalar: fraction of rows whose largest logit is the diagonal
};

/// CLIP's symmetric InfoNCE: logits M_ij = scale * <u_i / |u_i|, v_j / |v_j|> over a K x K
/// batch; the loss is the mean of the rows' cross-entropy against their diagonal and the
/// columns' against theirs, halved (so aligned pairs of a perfect match give 0, and K random
/// pairs about log K). `exclude` (bool [K, K], optional) leaves pairs out of both softmaxes,
/// e.g. false negatives of one task; the diagonal is never excluded.
InfoNceResult symmetric_infonce(const torch::Tensor& u, const torch::Tensor& v,
                                const torch::Tensor& scale, const torch::Tensor& exclude = {});

/// The K x K mask of pairs (i, j), i != j, with the same label: the false negatives of
/// elements sharing a task (or an episode).
torch::Tensor same_label_pairs(const torch::Tensor& labels);

}  // namespace tra::policy
