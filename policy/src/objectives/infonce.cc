#include "objectives/infonce.h"

namespace tra::policy {

torch::Tensor same_label_pairs(const torch::Tensor& labels) {
  const torch::Tensor same = labels.unsqueeze(1).eq(labels.unsqueeze(0));
  return same.logical_and(torch::eye(labels.size(0), torch::kBool).logical_not());
}

InfoNceResult symmetric_infonce(const torch::Tensor& u, const torch::Tensor& v,
                                const torch::Tensor& scale, const torch::Tensor& exclude) {
  namespace F = torch::nn::functional;
  TORCH_CHECK(u.dim() == 2 && u.sizes() == v.sizes(), "InfoNCE of [K, d] pairs");
  torch::Tensor logits = torch::matmul(F::normalize(u, F::NormalizeFuncOptions().dim(1)),
                                       F::normalize(v, F::NormalizeFuncOptions().dim(1)).t()) *
                         scale;
  if (exclude.defined()) logits = logits.masked_fill(exclude, -1e9);
  const torch::Tensor targets = torch::arange(u.size(0), torch::kLong);
  const torch::Tensor rows = F::cross_entropy(logits, targets, F::CrossEntropyFuncOptions().reduction(torch::kNone));
  const torch::Tensor columns =
      F::cross_entropy(logits.t(), targets, F::CrossEntropyFuncOptions().reduction(torch::kNone));
  InfoNceResult r;
  r.row_loss = rows;
  r.loss = 0.5 * (rows.mean() + columns.mean());
  r.accuracy = logits.argmax(1).eq(targets).to(torch::kFloat).mean();
  return r;
}

}  // namespace tra::policy
