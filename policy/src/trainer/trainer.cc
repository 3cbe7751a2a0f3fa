#include "policy/trainer.h"

#include <chrono>
#include <cmath>
#include <ctime>
#include <fstream>
#include <limits>
#include <numbers>
#include <stdexcept>

#include <torch/torch.h>

#include "models/model.h"
#include "objectives/infonce.h"
#include "objectives/losses.h"
#include "trainer/checkpoint_file.h"
#include "trainer/tensors.h"

namespace tra::policy {
namespace {

namespace fs = std::filesystem;
using Clock = std::chrono::steady_clock;

double value_of(const torch::Tensor& t) {
  return t.defined() ? t.item<double>() : std::numeric_limits<double>::quiet_NaN();
}

std::string utc_now() {
  const std::time_t now = std::time(nullptr);
  char text[32];
  std::strftime(text, sizeof text, "%Y-%m-%dT%H:%M:%SZ", std::gmtime(&now));
  return text;
}

// the fields that must agree for a run to go on from a checkpoint
nlohmann::json shape_of(const TrainConfig& c) {
  nlohmann::json j = c;
  for (const char* free : {"steps", "checkpoint_every", "log_every", "threads"}) j.erase(free);
  return j;
}

void validate(const TrainConfig& c) {
  auto require = [](bool ok, const std::string& what) {
    if (!ok) throw std::invalid_argument("training config: " + what);
  };
  require(c.mode == ObservationMode::kState || (c.image_size >= 16 && c.image_size % 16 == 0),
          "image_size " + std::to_string(c.image_size) + " must be a positive multiple of 16");
  require(c.latent >= 1 && c.hidden >= 1, "latent and hidden must be at least 1");
  require(c.encoder_layers >= 0 && c.head_layers >= 0, "layers must not be negative");
  require(c.batch >= 2, "batch must be at least 2 (the contrastive terms need negatives)");
  require(c.steps >= 0, "steps must not be negative");
  require(c.learning_rate > 0, "learning_rate must be positive");
  require(c.gamma >= 0 && c.gamma < 1, "gamma must be in [0, 1)");
  require(c.temperature > 0, "temperature must be positive");
  require(c.awr_beta > 0, "awr_beta must be positive");
  require(c.threads >= 1, "threads must be at least 1");
  require(c.weight_decay >= 0 && c.state_noise >= 0, "weight_decay and state_noise must not be negative");
  require(c.lr_schedule == "constant" || c.lr_schedule == "cosine",
          "lr_schedule '" + c.lr_schedule + "': expected 'constant' or 'cosine'");
  require(!c.head_remaining || c.method == Method::kTra || c.method == Method::kGrif ||
              c.method == Method::kAwr,
          "head_remaining needs a method with a goal encoder psi (tra, grif or awr), not " +
              to_string(c.method));
  require(c.checkpoint_every >= 1 && c.log_every >= 1, "checkpoint_every and log_every must be at least 1");
}

}  // namespace

TrainStatus train(const TrainConfig& config, const Dataset& data, const TrainOptions& options) {
  validate(config);
  if (config.mode != data.mode() || (data.mode() == ObservationMode::kPixels && config.image_size != data.image_size())) {
    throw std::invalid_argument("training config: mode '" + to_string(config.mode) +
                                "' (image size " + std::to_string(config.image_size) +
                                ") but the dataset was loaded in mode '" + to_string(data.mode()) +
                                "' (image size " + std::to_string(data.image_size()) + ")");
  }
  torch::set_num_threads(config.threads);
  torch::manual_seed(static_cast<std::uint64_t>(config.seed));
  const Vocabulary vocabulary = data.vocabulary();

  CheckpointInfo info;
  info.id = options.checkpoint.stem().string();
  info.path = options.checkpoint;
  info.config = config;
  info.scene = data.scene();
  info.observation_size = data.observation_size();
  info.frame_size = data.frame_size();
  info.vocabulary = vocabulary.words();
  info.tasks = data.tasks();
  info.data_fingerprint = data.fingerprint();
  info.episodes = static_cast<int>(data.episodes().size());
  info.data_steps = data.steps();

  PolicyModel model(config, data.observation_size(), vocabulary.size());
  const Normalisation observations = data.observation_normalisation();
  const Normalisation actions = data.action_normalisation();
  model->set_normalisation(observations.mean, observations.std, actions.mean, actions.std);
  std::unique_ptr<torch::optim::Optimizer> optimizer_owner;
  if (config.weight_decay > 0) {
    optimizer_owner = std::make_unique<torch::optim::AdamW>(
        model->parameters(),
        torch::optim::AdamWOptions(config.learning_rate).weight_decay(config.weight_decay));
  } else {
    optimizer_owner = std::make_unique<torch::optim::Adam>(
        model->parameters(), torch::optim::AdamOptions(config.learning_rate));
  }
  torch::optim::Optimizer& optimizer = *optimizer_owner;

  long long start = 0;
  std::error_code error;
  if (fs::exists(options.checkpoint, error)) {
    if (!options.resume) {
      throw std::invalid_argument("checkpoint '" + options.checkpoint.string() +
                                  "' exists: pass --resume to go on training it, or remove it");
    }
    const CheckpointInfo saved = read_checkpoint_info(options.checkpoint);
    if (shape_of(saved.config) != shape_of(config)) {
      throw std::invalid_argument("checkpoint '" + options.checkpoint.string() +
                                  "' was trained with another config: " +
                                  shape_of(saved.config).dump() + ", now " +
                                  shape_of(config).dump());
    }
    if (saved.data_fingerprint != info.data_fingerprint) {
      throw std::invalid_argument("checkpoint '" + options.checkpoint.string() +
                                  "' was trained on other data (fingerprint " +
                                  saved.data_fingerprint + ", now " + info.data_fingerprint + ")");
    }
    load_weights(options.checkpoint, model, &optimizer);
    start = saved.step;
    info.created_at = saved.created_at;
  }
  if (info.created_at.empty()) info.created_at = utc_now();

  // the candidates of waypoint planning, kept in every save
  constexpr int kEndStatesPerTask = 8;
  const EndStates end_states = end_states_of(data, kEndStatesPerTask);
  const BatchTensors tensors(data, vocabulary);
  // a resumed run draws batches of its own, not a replay of the first run's
  BatchSampler sampler(data, {config.batch, config.gamma, config.per_episode,
                              config.seed * 1000003ULL + static_cast<std::uint64_t>(start),
                              /*next_observations=*/config.method == Method::kAwr, config.stitch});
  std::ofstream metrics;
  if (options.metrics) {
    metrics.open(*options.metrics, std::ios::app);
    if (!metrics) {
      throw std::invalid_argument("metrics file '" + options.metrics->string() +
                                  "': cannot open it to append");
    }
  }

  model->train();
  TrainStatus status;
  status.steps = config.steps;
  status.step = start;
  const auto began = Clock::now();
  auto window_start = began;
  long long window_steps = 0, window_at_last_state = 0;
  for (long long step = start; step < config.steps; ++step) {
    const double warmup = config.warmup_steps > 0
                              ? std::min(1.0, static_cast<double>(step + 1) / config.warmup_steps)
                              : 1.0;
    const double decay =
        config.lr_schedule == "cosine"
            ? 0.5 * (1.0 + std::cos(std::numbers::pi * static_cast<double>(step) / static_cast<double>(config.steps)))
            : 1.0;
    const double learning_rate = config.learning_rate * warmup * decay;
    for (auto& group : optimizer.param_groups()) {
      group.options().set_lr(learning_rate);
    }
    const Batch drawn = sampler.next();
    window_at_last_state += drawn.positives_at_last_state;
    const TensorBatch batch = tensors.of(drawn, *model, /*augmented=*/true);
    const LossTerms terms = method_loss(model, batch);
    optimizer.zero_grad();
    terms.total.backward();
    optimizer.step();
    ++window_steps;

    const bool last = step + 1 == config.steps;
    if ((step + 1) % config.log_every == 0 || last) {
      const auto now = Clock::now();
      const double window_s = std::chrono::duration<double>(now - window_start).count();
      status.step = step + 1;
      status.loss = value_of(terms.total);
      status.bc_language = value_of(terms.bc_language);
      status.bc_goal = value_of(terms.bc_goal);
      status.nce_temporal = value_of(terms.nce_temporal);
      status.nce_task = value_of(terms.nce_task);
      status.accuracy_temporal = value_of(terms.accuracy_temporal);
      status.accuracy_task = value_of(terms.accuracy_task);
      status.awr_weight = value_of(terms.awr_weight);
      status.learning_rate = learning_rate;
      status.samples_per_s = window_s > 0 ? window_steps * config.batch / window_s : 0.0;
      status.elapsed_s = std::chrono::duration<double>(now - began).count();
      status.positives_at_last_state =
          static_cast<double>(window_at_last_state) / static_cast<double>(window_steps * config.batch);
      window_start = now;
      window_steps = 0;
      window_at_last_state = 0;
      if (!std::isfinite(status.loss)) {
        throw std::runtime_error("training diverged at step " + std::to_string(status.step) +
                                 ": the loss is " + std::to_string(status.loss));
      }
      if (metrics) {
        nlohmann::json line = {{"step", status.step}, {"loss", status.loss},
                               {"learning_rate", status.learning_rate},
                               {"samples_per_s", status.samples_per_s},
                               {"elapsed_s", status.elapsed_s},
                               {"positives_at_last_state", status.positives_at_last_state}};
        auto put = [&](const char* key, double v) {
          if (std::isfinite(v)) line[key] = v;
        };
        put("bc_language", status.bc_language);
        put("bc_goal", status.bc_goal);
        put("nce_temporal", status.nce_temporal);
        put("nce_task", status.nce_task);
        put("accuracy_temporal", status.accuracy_temporal);
        put("accuracy_task", status.accuracy_task);
        put("awr_weight", status.awr_weight);
        metrics << line.dump() << "\n" << std::flush;
      }
      if (options.on_log) options.on_log(status);
    }
    if ((step + 1) % config.checkpoint_every == 0 || last) {
      info.step = step + 1;
      model->eval();
      save_checkpoint(options.checkpoint, model, info, &optimizer, end_states);
      model->train();
    }
  }
  // nothing left to train: saved again as it is, with what a checkpoint now keeps beside its
  // weights (the end states of an older one)
  if (start >= config.steps) {
    info.step = start;
    model->eval();
    save_checkpoint(options.checkpoint, model, info, &optimizer, end_states);
  }
  return status;
}

HeldOutScores held_out_scores(const fs::path& checkpoint, const Dataset& data, int batch,
                              int batches, std::uint64_t seed) {
  LoadedCheckpoint loaded = load_checkpoint(checkpoint);
  PolicyModel& model = loaded.model;
  const Vocabulary vocabulary = Vocabulary::from_words(loaded.info.vocabulary);
  const BatchTensors tensors(data, vocabulary);
  torch::NoGradGuard no_grad;
  HeldOutScores scores;
  const TrainConfig& c = loaded.info.config;
  const bool aligned = c.method != Method::kGcbc && c.method != Method::kLcbc;

  // one element per episode, so that the only right future is the element's own
  BatchSampler sampler(data, {batch, c.gamma, 1, seed, c.method == Method::kAwr});
  double temporal = 0, bc_language = 0, bc_goal = 0;
  for (int i = 0; i < batches; ++i) {
    const TensorBatch b = tensors.of(sampler.next(), *model);
    const LossTerms terms = method_loss(model, b);
    if (terms.bc_language.defined()) bc_language += terms.bc_language.item<double>();
    if (terms.bc_goal.defined()) bc_goal += terms.bc_goal.item<double>();
    if (aligned) {
      temporal += symmetric_infonce(model->encode_state(b.observations).code,
                                    model->encode_goal(b.futures), model->temporal_scale())
                      .accuracy.item<double>();
    }
  }
  constexpr double kNone = std::numeric_limits<double>::quiet_NaN();
  scores.bc_language = takes_language(c.method) ? bc_language / batches : kNone;
  scores.bc_goal = takes_goals(c.method) ? bc_goal / batches : kNone;
  if (!aligned) return scores;
  scores.temporal = temporal / batches;

  // every task's instruction as the candidates; each held-out episode's goal picks one
  const auto& tasks = data.tasks();
  scores.tasks = static_cast<int>(tasks.size());
  std::vector<std::string> task_instruction(tasks.size());
  for (const auto& e : data.episodes()) {
    task_instruction[static_cast<std::size_t>(e.task_index)] =
        data.instructions()[static_cast<std::size_t>(e.instructions.front())];
  }
  const torch::Tensor language = model->encode_instruction(tensors.tokens(task_instruction));
  int right = 0;
  for (const auto& e : data.episodes()) {
    const torch::Tensor goal = model->encode_goal(tensors.observation(e, e.steps, *model));
    namespace F = torch::nn::functional;
    const torch::Tensor similarity =
        torch::matmul(F::normalize(goal, F::NormalizeFuncOptions().dim(1)),
                      F::normalize(language, F::NormalizeFuncOptions().dim(1)).t());
    right += similarity.argmax(1).item<int>() == e.task_index;
  }
  scores.task = static_cast<double>(right) / static_cast<double>(data.episodes().size());
  return scores;
}

}  // namespace tra::policy
