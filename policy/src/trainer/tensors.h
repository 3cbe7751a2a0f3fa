#pragma once
// Batches of the sampler as tensors for a model (torch; private to policy/).

#include <string>
#include <vector>

#include <torch/torch.h>

#include "models/model.h"
#include "objectives/losses.h"
#include "policy/dataset.h"

namespace tra::policy {

class BatchTensors final {
 public:
  /// Encodes every instruction of `data` once with `vocabulary`.
  BatchTensors(const Dataset& data, const Vocabulary& vocabulary);

  /// The batch as tensors, observations and actions normalised by `model`'s statistics; with
  /// `augmented`, pixels are shifted and jittered (augment()).
  TensorBatch of(const Batch& batch, const PolicyModelImpl& model, bool augmented = false) const;
  /// Token ids [N, L] of texts, 0-padded.
  torch::Tensor tokens(const std::vector<std::string>& texts) const;
  /// One observation of an episode as `model` reads it, a batch of one.
  Observations observation(const DatasetEpisode& episode, int step,
                           const PolicyModelImpl& model) const;

 private:
  const Dataset& data_;
  const Vocabulary& vocabulary_;
  std::vector<std::vector<std::int64_t>> encoded_;  // per Dataset::instructions()
};

/// Images [N, S, S, 3] uint8 of N images of S x S RGB bytes laid end to end.
torch::Tensor image_tensor(const std::uint8_t* bytes, std::int64_t count, int size);

/// Pads rows of token ids into an int64 tensor [N, longest].
torch::Tensor pad_tokens(const std::vector<std::vector<std::int64_t>>& rows);

}  // namespace tra::policy
