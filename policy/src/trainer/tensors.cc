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

torch::Tensor image_tensor(const std::uint8_t* bytes, std::int64_t count, int size) {
  return torch::from_blob(const_cast<std::uint8_t*>(bytes), {count, size, size, 3}, torch::kUInt8)
      .clone();
}

BatchTensors::BatchTensors(const Dataset& data, const Vocabulary& vocabulary)
    : data_(data), vocabulary_(vocabulary) {
  for (const auto& text : data.instructions()) encoded_.push_back(vocabulary.encode(text));
}

TensorBatch BatchTensors::of(const Batch& b, const PolicyModelImpl& model, bool augmented) const {
  const std::int64_t k = b.size, d = b.observation_size;
  auto matrix = [&](const std::vector<float>& values, std::int64_t width) {
    return torch::from_blob(const_cast<float*>(values.data()), {k, width}, torch::kFloat).clone();
  };
  auto longs = [&](const std::vector<int>& values) {
    return torch::tensor(std::vector<std::int64_t>(values.begin(), values.end()), torch::kLong);
  };
  auto observations = [&](const std::vector<float>& values, const std::vector<std::uint8_t>& images) {
    const Observations o = model.observe(
        matrix(values, d), b.image_size > 0 ? image_tensor(images.data(), k, b.image_size) : torch::Tensor());
    return augmented ? augment(o, model.config().state_noise) : o;
  };
  TensorBatch t;
  t.observations = observations(b.observations, b.images);
  // only awr's advantage reads the next observation; encoding it costs a fifth of a pixels step
  if (model.config().method == Method::kAwr) {
    TORCH_CHECK(!b.next_observations.empty(),
                "awr reads s_t+1: draw its batches with SamplerOptions::next_observations");
    t.next_observations = observations(b.next_observations, b.next_images);
  }
  t.futures = observations(b.futures, b.future_images);
  t.goals = observations(b.goals, b.goal_images);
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

Observations BatchTensors::observation(const DatasetEpisode& e, int step,
                                       const PolicyModelImpl& model) const {
  const std::int64_t d = data_.observation_size();
  const torch::Tensor vector =
      torch::from_blob(const_cast<float*>(e.observations.data()) + step * d, {1, d}, torch::kFloat)
          .clone();
  const int size = data_.image_size();
  if (size == 0) return model.observe(vector);
  const auto bytes = static_cast<std::size_t>(3 * size * size);
  return model.observe(vector, image_tensor(e.images.data() + static_cast<std::size_t>(step) * bytes, 1, size));
}

}  // namespace tra::policy
