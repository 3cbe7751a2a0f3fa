#include "models/model.h"

#include <cmath>

namespace tra::policy {

MlpImpl::MlpImpl(int in, int hidden, int hidden_layers, int out) {
  int width = in;
  for (int i = 0; i < hidden_layers; ++i) {
    net_->push_back(torch::nn::Linear(width, hidden));
    net_->push_back(torch::nn::LayerNorm(torch::nn::LayerNormOptions({hidden})));
    net_->push_back(torch::nn::ReLU());
    width = hidden;
  }
  net_->push_back(torch::nn::Linear(width, out));
  register_module("net", net_);
}

torch::Tensor MlpImpl::forward(const torch::Tensor& x) { return net_->forward(x); }

FilmMlpImpl::FilmMlpImpl(int in, int conditioning, int hidden, int hidden_layers, int out) {
  int width = in;
  for (int i = 0; i < hidden_layers; ++i) {
    layers_->push_back(torch::nn::Linear(width, hidden));
    norms_->push_back(torch::nn::LayerNorm(torch::nn::LayerNormOptions({hidden})));
    torch::nn::Linear modulation(conditioning, 2 * hidden);
    torch::NoGradGuard no_grad;
    modulation->weight.zero_();
    modulation->bias.zero_();
    modulations_->push_back(modulation);
    width = hidden;
  }
  out_ = torch::nn::Linear(width, out);
  register_module("layers", layers_);
  register_module("norms", norms_);
  register_module("modulations", modulations_);
  register_module("out", out_);
}

torch::Tensor FilmMlpImpl::forward(const torch::Tensor& x, const torch::Tensor& conditioning) {
  torch::Tensor h = x;
  for (std::size_t i = 0; i < layers_->size(); ++i) {
    h = norms_[i]->as<torch::nn::LayerNorm>()->forward(layers_[i]->as<torch::nn::Linear>()->forward(h));
    const auto scale_shift =
        modulations_[i]->as<torch::nn::Linear>()->forward(conditioning).chunk(2, 1);
    h = torch::relu(h * (1 + scale_shift[0]) + scale_shift[1]);
  }
  return out_->forward(h);
}

ImageEncoderImpl::ImageEncoderImpl(int image_size) {
  int channels = 3, side = image_size;
  // images larger than 64 pixels are first halved by cheap 8-channel layers, so that a small
  // object keeps its pixels at about the cost of the 64-pixel trunk
  std::vector<int> widths;
  for (int s = image_size; s > 64; s = (s + 1) / 2) widths.push_back(8);
  for (const int out : {16, 32, 32, 32}) widths.push_back(out);
  for (const int out : widths) {
    net_->push_back(torch::nn::Conv2d(torch::nn::Conv2dOptions(channels, out, 3).stride(2).padding(1)));
    net_->push_back(torch::nn::ReLU());
    channels = out;
    side = (side + 1) / 2;
  }
  net_->push_back(torch::nn::Flatten());
  output_size_ = channels * side * side;
  register_module("net", net_);
}

torch::Tensor ImageEncoderImpl::forward(const torch::Tensor& images) {
  // oneDNN's convolutions run about 1.5x faster on channels-last (NHWC) images here
  return net_->forward(images.contiguous(torch::MemoryFormat::ChannelsLast));
}

Observations augment(const Observations& o, double state_noise, int shift) {
  if (!o.images.defined()) {
    if (state_noise <= 0) return o;
    return {o.vector + torch::randn_like(o.vector) * state_noise, {}};
  }
  const std::int64_t batch = o.images.size(0), side = o.images.size(2);
  namespace F = torch::nn::functional;
  const torch::Tensor padded =
      F::pad(o.images, F::PadFuncOptions({shift, shift, shift, shift}).mode(torch::kReplicate));
  const torch::Tensor offsets = torch::randint(0, 2 * shift + 1, {batch, 2}, torch::kLong);
  const auto at = offsets.accessor<std::int64_t, 2>();
  std::vector<torch::Tensor> shifted;
  shifted.reserve(static_cast<std::size_t>(batch));
  for (std::int64_t i = 0; i < batch; ++i) {
    shifted.push_back(padded[i].narrow(1, at[i][0], side).narrow(2, at[i][1], side));
  }
  torch::Tensor images = torch::stack(shifted);
  const torch::Tensor brightness = (torch::rand({batch, 1, 1, 1}) - 0.5) * 0.2;
  const torch::Tensor contrast = 0.8 + torch::rand({batch, 1, 1, 1}) * 0.4;
  const torch::Tensor mean = images.mean({1, 2, 3}, true);
  images = (images - mean) * contrast + mean + brightness;
  return {o.vector, images};
}

InstructionEncoderImpl::InstructionEncoderImpl(std::int64_t vocabulary, int embedding, int hidden,
                                               int out)
    : words_(register_module(
          "words", torch::nn::Embedding(torch::nn::EmbeddingOptions(vocabulary, embedding)
                                            .padding_idx(0)))),
      mlp_(register_module("mlp", Mlp(embedding, hidden, 1, out))) {}

torch::Tensor InstructionEncoderImpl::forward(const torch::Tensor& tokens) {
  const torch::Tensor mask = tokens.ne(0).to(torch::kFloat).unsqueeze(-1);
  const torch::Tensor mean =
      (words_->forward(tokens) * mask).sum(1) / mask.sum(1).clamp_min(1.0);
  return mlp_->forward(mean);
}

namespace {
bool aligned(Method m) { return m == Method::kTra || m == Method::kGrif || m == Method::kAwr; }
}  // namespace

PolicyModelImpl::PolicyModelImpl(const TrainConfig& config, int observation_size,
                                 std::int64_t vocabulary)
    : config_(config) {
  const int d = config.latent;
  int features = observation_size;
  if (config.mode == ObservationMode::kPixels) {
    state_images_ = register_module("state_images", ImageEncoder(config.image_size));
    if (takes_goals(config.method)) {
      goal_images_ = register_module("goal_images", ImageEncoder(config.image_size));
    }
    features += state_images_->output_size();
  }
  int state_code = d, z = d, head_layers = config.head_layers;
  const int remaining = config.head_remaining ? d : 0;
  if (aligned(config.method)) {
    phi_ = register_module("phi", Mlp(features, config.hidden, config.encoder_layers, d));
    psi_ = register_module("psi", Mlp(features, config.hidden, config.encoder_layers, d));
    if (config.head_features) state_code += features;
  } else {
    // early fusion: the same depth as encoders plus head, over the raw inputs
    state_code = features;
    z = config.method == Method::kGcbc ? features : d;
    head_layers += config.encoder_layers;
  }
  if (takes_language(config.method)) {
    xi_ = register_module("xi", InstructionEncoder(vocabulary, config.word_embedding,
                                                   config.hidden, d));
  }
  if (config.film) {
    film_head_ =
        register_module("head", FilmMlp(state_code + z + remaining, z, config.hidden, head_layers, 7));
  } else {
    head_ = register_module("head", Mlp(state_code + z + remaining, config.hidden, head_layers, 7));
  }
  const double initial = std::log(1.0 / config.temperature);
  log_temporal_scale_ = register_parameter("log_temporal_scale", torch::full({1}, initial));
  log_task_scale_ = register_parameter("log_task_scale", torch::full({1}, initial));
  observation_mean_ = register_buffer("observation_mean", torch::zeros({observation_size}));
  observation_std_ = register_buffer("observation_std", torch::ones({observation_size}));
  action_mean_ = register_buffer("action_mean", torch::zeros({6}));
  action_std_ = register_buffer("action_std", torch::ones({6}));
}

torch::Tensor PolicyModelImpl::normalise(const torch::Tensor& observation) const {
  // bounded, so that a state far outside the data (an object knocked over) cannot swamp the rest
  constexpr double kBound = 5.0;
  return ((observation - observation_mean_) / observation_std_).clamp(-kBound, kBound);
}

Observations PolicyModelImpl::observe(const torch::Tensor& vectors,
                                      const torch::Tensor& images) const {
  Observations o{normalise(vectors), {}};
  if (state_images_) {
    TORCH_CHECK(images.defined(), "a pixels model needs images");
    o.images = images.permute({0, 3, 1, 2}).to(torch::kFloat) / 255.0 - 0.5;
  }
  return o;
}

torch::Tensor PolicyModelImpl::normalise_action(const torch::Tensor& action) const {
  const torch::Tensor motion = (action.slice(1, 0, 6) - action_mean_) / action_std_;
  const torch::Tensor gripper = action.slice(1, 6, 7).gt(0.5).to(torch::kFloat) * 2.0 - 1.0;
  return torch::cat({motion, gripper}, 1);
}

torch::Tensor PolicyModelImpl::denormalise_action(const torch::Tensor& normalised) const {
  const torch::Tensor motion = normalised.slice(1, 0, 6) * action_std_ + action_mean_;
  const torch::Tensor gripper = normalised.slice(1, 6, 7).gt(0.0).to(torch::kFloat);
  return torch::cat({motion, gripper}, 1);
}

namespace {
torch::Tensor features_of(const Observations& o, ImageEncoder& images) {
  return images ? torch::cat({images->forward(o.images), o.vector}, 1) : o.vector;
}
}  // namespace

EncodedState PolicyModelImpl::encode_state(const Observations& observation) {
  const torch::Tensor f = features_of(observation, state_images_);
  if (!phi_) return {f, f, {}};
  const torch::Tensor code = phi_->forward(f);
  EncodedState encoded{code, config_.head_features ? torch::cat({code, f}, 1) : code, {}};
  if (config_.head_remaining) {
    encoded.goal_code = psi_->forward(goal_images_ ? features_of(observation, goal_images_) : f);
  }
  return encoded;
}

torch::Tensor PolicyModelImpl::encode_goal(const Observations& observation) {
  const torch::Tensor f = features_of(observation, goal_images_);
  return psi_ ? psi_->forward(f) : f;
}

torch::Tensor PolicyModelImpl::encode_instruction(const torch::Tensor& tokens) {
  TORCH_CHECK(!xi_.is_empty(), "this method takes no instructions");
  return xi_->forward(tokens);
}

torch::Tensor PolicyModelImpl::act(const EncodedState& state, const torch::Tensor& z) {
  const torch::Tensor input = state.goal_code.defined()
                                  ? torch::cat({state.head_input, z, z - state.goal_code}, 1)
                                  : torch::cat({state.head_input, z}, 1);
  return film_head_ ? film_head_->forward(input, z) : head_->forward(input);
}

torch::Tensor PolicyModelImpl::temporal_scale() const {
  return log_temporal_scale_.clamp_max(std::log(100.0)).exp();
}

torch::Tensor PolicyModelImpl::task_scale() const {
  return log_task_scale_.clamp_max(std::log(100.0)).exp();
}

void PolicyModelImpl::set_normalisation(const std::vector<float>& observation_mean,
                                        const std::vector<float>& observation_std,
                                        const std::vector<float>& action_mean,
                                        const std::vector<float>& action_std) {
  torch::NoGradGuard no_grad;
  auto put = [](torch::Tensor& to, const std::vector<float>& values) {
    TORCH_CHECK(static_cast<std::int64_t>(values.size()) == to.numel(),
                "normalisation of ", values.size(), " values for a buffer of ", to.numel());
    to.copy_(torch::tensor(values));
  };
  put(observation_mean_, observation_mean);
  put(observation_std_, observation_std);
  put(action_mean_, action_mean);
  put(action_std_, action_std);
}

}  // namespace tra::policy
