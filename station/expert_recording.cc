#include "expert_recording.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <random>
#include <stdexcept>

#include "sim/expert.h"
#include "sim/object_state.h"
#include "sim/staged_start.h"

namespace tra::station {
namespace {

using Clock = std::chrono::steady_clock;

// the episode's noise, a stream of its own so that it never repeats the world's placement draws
std::mt19937_64 noise_generator(std::uint64_t seed) {
  std::seed_seq sequence{static_cast<std::uint32_t>(seed), static_cast<std::uint32_t>(seed >> 32),
                         std::uint32_t{0xDA27}};
  return std::mt19937_64(sequence);
}

// the expert, noting when each decision starts so a step's wall time leaves out rendering, and
// perturbing the translation it hands the world while remembering its own clean action
class TimedExpert final : public sim::Driver {
 public:
  TimedExpert(std::vector<sim::ExpertStep> plan, double noise_m, double max_translation_m,
              std::uint64_t seed)
      : expert_(std::move(plan)),
        noise_m_(noise_m),
        max_translation_m_(max_translation_m),
        rng_(noise_generator(seed)) {}

  sim::Action act(const sim::World& world) override {
    step_started_ = Clock::now();
    clean_action_ = expert_.act(world);
    sim::Action executed = clean_action_;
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
  double seconds_since_step_started() const {
    return std::chrono::duration<double>(Clock::now() - step_started_).count();
  }
  // the expert's own decision behind the last action handed out
  const sim::Action& clean_action() const { return clean_action_; }

 private:
  sim::ScriptedExpert expert_;
  double noise_m_;
  double max_translation_m_;
  std::mt19937_64 rng_;
  Clock::time_point step_started_;
  sim::Action clean_action_{};
};

}  // namespace

sim::EpisodeRecord record_expert_episode(sim::World& world, sim::Renderer* renderer,
                                         const sim::Task& task, std::uint64_t seed,
                                         const ExpertRecordingOptions& options) {
  if (!std::isfinite(options.translation_noise_m) || options.translation_noise_m < 0.0) {
    throw std::invalid_argument("translation noise must be a finite number of metres >= 0, not " +
                                std::to_string(options.translation_noise_m));
  }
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
  // run_episode resets the world the same way; this captures the state it starts from
  if (options.staged_start) {
    world.reset(seed, sim::episode_start(world.scene(), task, sim::load_tasks(world.scene()), seed,
                                         true)
                          .conditions);
  } else {
    world.reset(seed, task.start);
  }
  sim::TaskMonitor monitor(task, world);
  capture(world, monitor.update(world));

  TimedExpert expert(task.expert, options.translation_noise_m,
                     world.options().action_limits.max_translation_m, seed);
  // run_episode keeps the executed (perturbed) actions; the record keeps the expert's own
  std::vector<sim::Action> clean_actions;
  sim::EpisodeOptions episode_options;
  episode_options.stop_on_success = false;
  episode_options.staged_start = options.staged_start;
  episode_options.on_step = [&](const sim::World& w, const sim::Action&,
                                const sim::TaskProgress& progress) {
    record.step_wall_s.push_back(expert.seconds_since_step_started());
    clean_actions.push_back(expert.clean_action());
    capture(w, progress);
  };
  sim::EpisodeResult e = sim::run_episode(world, task, expert, seed, episode_options);

  record.summary = sim::summarise_episode(e, options.kind, started);
  sim::EpisodeSummary& s = record.summary;
  s.cameras = options.cameras;
  if (!options.cameras.empty()) {
    s.frame_width = options.frame_width;
    s.frame_height = options.frame_height;
  }
  s.control_hz = world.options().control_hz;
  record.states = std::move(e.states);
  record.actions = std::move(clean_actions);
  return record;
}

}  // namespace tra::station
