#include "store/expert_recording.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <random>
#include <stdexcept>

#include "sim/episodes/episode.h"
#include "sim/episodes/object_state.h"
#include "sim/tasks/expert.h"

namespace tra::station {
namespace {

using Clock = std::chrono::steady_clock;

// the episode's noise, a stream of its own so that it never repeats the world's placement draws
std::mt19937_64 noise_generator(std::uint64_t seed) {
  std::seed_seq sequence{static_cast<std::uint32_t>(seed), static_cast<std::uint32_t>(seed >> 32),
                         std::uint32_t{0xDA27}};
  return std::mt19937_64(sequence);
}

// a driver, noting when each decision starts so that a step's wall time leaves out rendering
class TimedDriver final : public sim::Driver {
 public:
  explicit TimedDriver(sim::Driver& driver) : driver_(driver) {}
  sim::Action act(const sim::World& world) override {
    step_started_ = Clock::now();
    return driver_.act(world);
  }
  bool finished() const override { return driver_.finished(); }
  std::string name() const override { return driver_.name(); }
  double seconds_since_step_started() const {
    return std::chrono::duration<double>(Clock::now() - step_started_).count();
  }

 private:
  sim::Driver& driver_;
  Clock::time_point step_started_;
};

// the expert, perturbing the translation it hands the world while remembering its own clean
// actions
class NoisyExpert final : public sim::Driver {
 public:
  NoisyExpert(std::vector<sim::ExpertStep> plan, double noise_m, double max_translation_m,
              std::uint64_t seed, bool random_placement)
      : expert_(std::move(plan), random_placement ? std::optional(seed) : std::nullopt),
        noise_m_(noise_m),
        max_translation_m_(max_translation_m),
        rng_(noise_generator(seed)) {}

  sim::Action act(const sim::World& world) override {
    const sim::Action clean = expert_.act(world);
    clean_actions_.push_back(clean);
    sim::Action executed = clean;
    if (noise_m_ > 0.0) {
      std::normal_distribution<double> noise(0.0, noise_m_);
      for (int i = 0; i < 3; ++i) {
        executed[i] =
            std::clamp(executed[i] + noise(rng_), -max_translation_m_, max_translation_m_);
      }
    }
    return executed;
  }
  bool finished() const override { return expert_.finished(); }
  std::string name() const override { return expert_.name(); }
  // the expert's own decisions behind the actions handed out, in order
  std::vector<sim::Action> take_clean_actions() { return std::move(clean_actions_); }

 private:
  sim::ScriptedExpert expert_;
  double noise_m_;
  double max_translation_m_;
  std::mt19937_64 rng_;
  std::vector<sim::Action> clean_actions_;
};

}  // namespace

sim::EpisodeRecord record_episode(sim::World& world, sim::Renderer* renderer,
                                  const sim::Task& task, sim::Driver& driver, std::uint64_t seed,
                                  const RecordingOptions& options) {
  if (!options.cameras.empty() && renderer == nullptr) {
    throw std::invalid_argument("recording camera frames needs a renderer");
  }
  const auto started = std::chrono::system_clock::now();
  sim::EpisodeRecord record;
  auto capture = [&](const sim::World& w, const sim::TaskProgress& progress) {
    for (const auto& camera : options.cameras) {
      record.frames[camera].push_back(
          renderer->render(w.data(), camera, options.frame_width, options.frame_height));
    }
    std::vector<std::uint8_t> met;
    for (const auto& goal : progress.sub_goals) met.push_back(goal.met);
    record.sub_goals_met.push_back(std::move(met));
    record.proprio.push_back(w.proprio());
    record.object_states.push_back(sim::object_state(w));
    if (options.on_state) options.on_state(w, progress);
  };
  sim::EpisodeOptions episode_options;
  episode_options.stop_on_success = options.stop_on_success;
  episode_options.staged_start = options.staged_start;
  episode_options.staged_by_expert = options.staged_by_expert;
  episode_options.random_placement = options.random_placement;
  episode_options.arm_start_probability = options.arm_start_probability;
  episode_options.on_start = [&](const sim::World& w, const sim::TaskProgress& progress) {
    capture(w, progress);
    if (options.review_video) options.review_video->capture(w);
  };
  TimedDriver timed(driver);
  episode_options.on_step = [&](const sim::World& w, const sim::Action& action,
                                const sim::TaskProgress& progress) {
    record.step_wall_s.push_back(timed.seconds_since_step_started());
    record.actions.push_back(action);
    capture(w, progress);
  };
  if (options.review_video) {
    episode_options.on_substep = [&](const sim::World& w, int substep) {
      options.review_video->after_substep(w, substep);
    };
  }
  sim::EpisodeResult e = sim::run_episode(world, task, timed, seed, episode_options);

  record.summary = sim::summarise_episode(e, options.kind, started);
  sim::EpisodeSummary& s = record.summary;
  s.start.random_placement = options.random_placement;
  s.cameras = options.cameras;
  if (!options.cameras.empty()) {
    s.frame_width = options.frame_width;
    s.frame_height = options.frame_height;
  }
  s.control_hz = world.options().control_hz;
  s.physics = sim::to_string(world.options().physics);
  record.states = std::move(e.states);
  return record;
}

sim::EpisodeRecord record_expert_episode(sim::World& world, sim::Renderer* renderer,
                                         const sim::Task& task, std::uint64_t seed,
                                         const ExpertRecordingOptions& options) {
  if (!std::isfinite(options.translation_noise_m) || options.translation_noise_m < 0.0) {
    throw std::invalid_argument("translation noise must be a finite number of metres >= 0, not " +
                                std::to_string(options.translation_noise_m));
  }
  NoisyExpert expert(task.expert, options.translation_noise_m,
                     world.options().action_limits.max_translation_m, seed,
                     options.random_placement);
  RecordingOptions recording = options;
  recording.stop_on_success = false;
  sim::EpisodeRecord record = record_episode(world, renderer, task, expert, seed, recording);
  // the world executed the perturbed actions; the record keeps the expert's own. An expert may
  // be asked once more after its last step and find its plan done: that decision was not taken
  std::vector<sim::Action> clean = expert.take_clean_actions();
  clean.resize(record.actions.size());
  record.actions = std::move(clean);
  record.summary.start.action_noise_m = options.translation_noise_m;
  return record;
}

}  // namespace tra::station
