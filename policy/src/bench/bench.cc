#include "policy/bench.h"

#include <torch/torch.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <fstream>
#include <stdexcept>

#include "models/model.h"
#include "objectives/losses.h"
#include "policy/observation.h"
#include "policy/policy.h"
#include "policy/vocabulary.h"
#include "sim/render/renderer.h"
#include "sim/scene/scene.h"
#include "trainer/checkpoint_file.h"
#include "trainer/tensors.h"

namespace tra::policy {
namespace {

using Clock = std::chrono::steady_clock;

double ms_since(Clock::time_point start) {
  return std::chrono::duration<double, std::milli>(Clock::now() - start).count();
}

LatencyMs latency_of(std::vector<double> ms) {
  if (ms.empty()) return {};
  std::sort(ms.begin(), ms.end());
  const auto p90 = static_cast<std::size_t>(std::ceil(0.9 * static_cast<double>(ms.size()))) - 1;
  return {ms[ms.size() / 2], ms[std::min(p90, ms.size() - 1)]};
}

// a batch as the sampler hands it over, before the model observes it: raw vectors, uint8
// images, raw actions (the gripper as 0 / 1), 0-padded tokens and labels
struct RawBatch {
  torch::Tensor vectors[4];  // observations, next observations, futures, goals
  torch::Tensor images[4];   // pixels mode, [B, S, S, 3] uint8; undefined in state mode
  torch::Tensor actions, tokens, episodes, tasks;
};

void check(const TrainingBenchOptions& o) {
  auto require = [](bool ok, const std::string& what) {
    if (!ok) throw std::invalid_argument("policy bench: " + what);
  };
  const TrainConfig& c = o.config;
  require(c.batch >= 2, "batch " + std::to_string(c.batch) + ": at least 2 (negatives)");
  require(c.threads >= 1, "threads " + std::to_string(c.threads) + ": at least 1");
  require(c.per_episode >= 1, "per_episode must be at least 1");
  require(o.observation_size >= 1, "observation_size must be at least 1");
  require(o.vocabulary >= 3, "vocabulary of " + std::to_string(o.vocabulary) +
                                 " ids: at least one word beside the two reserved ids");
  require(o.instruction_length >= 2, "instruction_length must be at least 2");
  require(o.tasks >= 1, "tasks must be at least 1");
  require(o.warmup_steps >= 0 && o.steps >= 1, "needs at least one timed step");
  require(c.mode == ObservationMode::kState || (c.image_size >= 16 && c.image_size % 16 == 0),
          "image_size " + std::to_string(c.image_size) + " must be a positive multiple of 16");
}

RawBatch synthetic_batch(const TrainingBenchOptions& o) {
  const TrainConfig& c = o.config;
  const std::int64_t b = c.batch, length = o.instruction_length;
  torch::manual_seed(o.seed);
  RawBatch r;
  for (int k = 0; k < 4; ++k) {
    r.vectors[k] = torch::randn({b, o.observation_size});
    if (c.mode == ObservationMode::kPixels) {
      r.images[k] = torch::randint(0, 256, {b, c.image_size, c.image_size, 3}, torch::kUInt8);
    }
  }
  r.actions = torch::randn({b, 7}) * 0.01;
  r.actions.select(1, 6).copy_(torch::randint(0, 2, {b}).to(torch::kFloat));
  // instructions of 2 .. length words, the rest padding
  const torch::Tensor words = torch::arange(b, torch::kLong).remainder(length - 1) + 2;
  r.tokens = torch::randint(2, o.vocabulary, {b, length}, torch::kLong)
                 .masked_fill(torch::arange(length, torch::kLong).unsqueeze(0) >=
                                  words.clamp_max(length).unsqueeze(1),
                              0);
  r.episodes = torch::arange(b, torch::kLong).floor_divide(c.per_episode);
  r.tasks = r.episodes.remainder(o.tasks);
  return r;
}

// what BatchTensors::of does with a sampled batch: observe the observation sets (and augment
// them; the next observations only for awr) and normalise the actions
TensorBatch observed(const PolicyModelImpl& model, const RawBatch& r, bool augmented) {
  auto observe = [&](int k) {
    const Observations o = model.observe(r.vectors[k], r.images[k]);
    return augmented ? augment(o, model.config().state_noise) : o;
  };
  TensorBatch t;
  t.observations = observe(0);
  if (model.config().method == Method::kAwr) t.next_observations = observe(1);
  t.futures = observe(2);
  t.goals = observe(3);
  t.actions = model.normalise_action(r.actions);
  t.tokens = r.tokens;
  t.episodes = r.episodes;
  t.tasks = r.tasks;
  return t;
}

std::map<std::string, double> terms_of(const LossTerms& t) {
  std::map<std::string, double> out;
  auto put = [&](const char* name, const torch::Tensor& v) {
    if (v.defined()) out[name] = v.item<double>();
  };
  put("total", t.total);
  put("bc_language", t.bc_language);
  put("bc_goal", t.bc_goal);
  put("nce_temporal", t.nce_temporal);
  put("nce_task", t.nce_task);
  return out;
}

// removes a file when it goes out of scope
struct RemovedAtExit {
  std::filesystem::path path;
  ~RemovedAtExit() {
    std::error_code ignored;
    std::filesystem::remove(path, ignored);
  }
};

}  // namespace

TrainingBenchResult bench_training(const TrainingBenchOptions& o) {
  check(o);
  const TrainConfig& c = o.config;
  torch::set_num_threads(c.threads);
  const RawBatch raw = synthetic_batch(o);
  PolicyModel model(c, o.observation_size, o.vocabulary);
  torch::optim::Adam optimizer(model->parameters(), torch::optim::AdamOptions(c.learning_rate));
  model->train();

  TrainingBenchResult result;
  for (const auto& p : model->named_parameters()) {
    result.parameters += p.value().numel();
    result.parameter_shapes[p.key()] = p.value().sizes().vec();
  }
  const bool augmented = c.mode == ObservationMode::kPixels;
  double timed_ms = 0;
  for (int step = 0; step < o.warmup_steps + o.steps; ++step) {
    const auto start = Clock::now();
    const TensorBatch batch = observed(*model, raw, augmented);
    const LossTerms terms = method_loss(model, batch);
    optimizer.zero_grad();
    terms.total.backward();
    optimizer.step();
    const double ms = ms_since(start);
    if (step == 0) result.first_loss = terms.total.item<double>();
    if (step >= o.warmup_steps) {
      result.step_ms.push_back(ms);
      timed_ms += ms;
    }
  }
  result.samples_per_s = 1e3 * c.batch * o.steps / timed_ms;
  return result;
}

std::map<std::string, double> write_loss_check(const TrainingBenchOptions& o,
                                               const std::filesystem::path& file) {
  check(o);
  const TrainConfig& c = o.config;
  torch::set_num_threads(c.threads);
  const RawBatch raw = synthetic_batch(o);
  PolicyModel model(c, o.observation_size, o.vocabulary);
  model->train();
  const LossTerms terms = method_loss(model, observed(*model, raw, /*augmented=*/false));
  const std::map<std::string, double> values = terms_of(terms);

  c10::Dict<std::string, torch::Tensor> parameters, batch;
  for (const auto& p : model->named_parameters()) parameters.insert(p.key(), p.value().detach());
  for (const auto& b : model->named_buffers()) parameters.insert(b.key(), b.value());
  const char* sets[4] = {"observations", "next_observations", "futures", "goals"};
  for (int k = 0; k < 4; ++k) {
    batch.insert(std::string(sets[k]) + "_vectors", raw.vectors[k]);
    if (raw.images[k].defined()) batch.insert(std::string(sets[k]) + "_images", raw.images[k]);
  }
  batch.insert("actions", raw.actions);
  batch.insert("tokens", raw.tokens);
  batch.insert("episodes", raw.episodes);
  batch.insert("tasks", raw.tasks);
  c10::Dict<std::string, double> loss;
  for (const auto& [name, value] : values) loss.insert(name, value);
  c10::impl::GenericDict all(c10::StringType::get(), c10::AnyType::get());
  all.insert("parameters", parameters);
  all.insert("batch", batch);
  all.insert("loss", loss);
  const std::vector<char> bytes = torch::pickle_save(all);
  std::ofstream out(file, std::ios::binary);
  out.write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
  if (!out) throw std::invalid_argument("loss check file '" + file.string() + "': cannot write it");
  return values;
}

InferenceBenchResult bench_inference(const InferenceBenchOptions& o) {
  if (o.steps < 1 || o.warmup_steps < 0) {
    throw std::invalid_argument("policy bench: needs at least one timed control step");
  }
  const bool pixels = o.config.mode == ObservationMode::kPixels;
  const sim::Scene scene = sim::load_scene(o.scene);
  const int observation_size = pixels ? 7 : StateObservation(scene).size();
  torch::set_num_threads(std::max(1, o.threads));
  {
    PolicyModel untrained(o.config, observation_size,
                          static_cast<std::int64_t>(o.words.size()) + 2);
    untrained->eval();
    CheckpointInfo info;
    info.id = o.checkpoint.stem().string();
    info.path = o.checkpoint;
    info.config = o.config;
    info.scene = scene.name;
    info.observation_size = observation_size;
    info.frame_size = pixels ? o.frame_size : 0;
    info.vocabulary = o.words;
    info.data_fingerprint = "bench";
    save_checkpoint(o.checkpoint, untrained, info);
  }
  const RemovedAtExit checkpoint_file{o.checkpoint};

  InferenceBenchResult result;
  std::unique_ptr<Policy> policy = Policy::load(o.checkpoint, scene.name);
  policy->condition_on_instruction(o.instruction);
  sim::World world(scene);
  std::vector<double> act_ms;
  for (int step = 0; step < o.warmup_steps + o.steps; ++step) {
    if (step % 20 == 0) world.reset(static_cast<std::uint64_t>(step / 20));
    const auto start = Clock::now();
    const sim::Action action = policy->act(world);
    const double ms = ms_since(start);
    if (step >= o.warmup_steps) act_ms.push_back(ms);
    world.step(action);
  }
  result.act = latency_of(act_ms);
  policy.reset();

  // the network alone, on the observation of the world as it now is
  LoadedCheckpoint loaded = load_checkpoint(o.checkpoint);
  PolicyModel& model = loaded.model;
  for (const auto& p : model->parameters()) result.parameters += p.numel();
  torch::NoGradGuard no_grad;
  const Vocabulary vocabulary = Vocabulary::from_words(o.words);
  const torch::Tensor z = model->encode_instruction(pad_tokens({vocabulary.encode(o.instruction)}));
  std::vector<float> vector;
  std::vector<std::uint8_t> image;
  std::unique_ptr<sim::Renderer> renderer;
  if (pixels) {
    renderer = std::make_unique<sim::Renderer>(world.model());
    const sim::Proprio proprio = world.proprio();
    vector.assign(proprio.begin(), proprio.end());
    image = downsample(renderer->render(world.data(), kPolicyCamera, o.frame_size, o.frame_size),
                       o.config.image_size);
  } else {
    vector = StateObservation(scene)(world);
  }
  std::vector<double> network_ms, render_ms;
  float sink = 0;
  for (int step = 0; step < o.warmup_steps + o.steps; ++step) {
    const auto start = Clock::now();
    const Observations s = model->observe(
        torch::tensor(vector, torch::kFloat).unsqueeze(0),
        pixels ? image_tensor(image.data(), 1, o.config.image_size) : torch::Tensor());
    const torch::Tensor raw = model->denormalise_action(model->act(model->encode_state(s), z));
    sink += raw.accessor<float, 2>()[0][0];
    const double ms = ms_since(start);
    if (step >= o.warmup_steps) network_ms.push_back(ms);
  }
  if (pixels) {
    for (int step = 0; step < o.warmup_steps + o.steps; ++step) {
      const auto start = Clock::now();
      image = downsample(renderer->render(world.data(), kPolicyCamera, o.frame_size, o.frame_size),
                         o.config.image_size);
      const double ms = ms_since(start);
      if (step >= o.warmup_steps) render_ms.push_back(ms);
    }
  }
  if (!std::isfinite(sink))
    throw std::runtime_error("policy bench: the network's action is not finite");
  result.network = latency_of(network_ms);
  result.render = latency_of(render_ms);
  return result;
}

}  // namespace tra::policy
