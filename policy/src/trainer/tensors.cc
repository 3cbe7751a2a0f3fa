#include "trainer/tensors.h"

#include <algorithm>

namespace tra::policy {

torch::Tensor pad_tokens(const std::vector<std::vector<std::int64_t>>& rows) {
  std::size_t longest = 1;
  for (const auto& r : rows) longest = std::max(longest, r.size());
  torch::Tensor t = torch::zeros({static_cast<std::int64_t>(rows.size()),
                                  static_cast<std::int64_t>(longest)},
                                 torch::kLong);
  auto a = t.accessor<std::int64_t, 2>();
  for (std::size_t i = 0; i < rows.size(); ++i) {
    for (std::size_t k = 0; k < rows[i].size(); ++k) {
      a[static_cast<std::int64_t>(i)][static_cast<std::int64_t>(k)] = rows[i][k];
    }
  }
  return t;
}

BatchTensors::BatchTensors(const Dataset& data, const Vocabulary& vocabulary)
    : data_(data), vocabulary_(vocabulary) {
  for (const auto& text : data.instructions()) encoded_.push_back(vocabulary.encode(text));
}

TensorBatch BatchTensors::of(const Batch& b, const PolicyModelImpl& model) const {
  const std::int64_t k = b.size, d = b.observation_size;
  auto matrix = [&](const std::vector<float>& values, std::int64_t width) {
    return torch::from_blob(const_cast<float*>(values.data()), {k, width}, torch::kFloat).clone();
  };
  auto longs = [&](const std::vector<int>& values) {
    return torch::tensor(std::vector<std::int64_t>(values.begin(), values.end()), torch::kLong);
  };
  TensorBatch t;
  t.observations = model.normalise(matrix(b.observations, d));
  t.next_observations = model.normalise(matrix(b.next_observations, d));
  t.futures = model.normalise(matrix(b.futures, d));
  t.goals = model.normalise(matrix(b.goals, d));
  t.actions = model.normalise_action(matrix(b.actions, 7));
  std::vector<std::vector<std::int64_t>> rows;
  rows.reserve(b.instructions.size());
  for (const int i : b.instructions) rows.push_back(encoded_[static_cast<std::size_t>(i)]);
  t.tokens = pad_tokens(rows);
  t.episodes = longs(b.episodes);
  t.tasks = longs(b.tasks);
  return t;
}

torch::Tensor BatchTensors::tokens(const std::vector<std::string>& texts) const {
  std::vector<std::vector<std::int64_t>> rows;
  for (const auto& text : texts) rows.push_back(vocabulary_.encode(text));
  return pad_tokens(rows);
}

torch::Tensor BatchTensors::observation(const DatasetEpisode& e, int step) const {
  const std::int64_t d = data_.observation_size();
  return torch::from_blob(const_cast<float*>(e.observations.data()) + step * d, {d}, torch::kFloat)
      .clone();
}

}  // namespace tra::policy
