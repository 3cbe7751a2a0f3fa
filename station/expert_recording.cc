#include "expert_recording.h"

#include <chrono>

#include "sim/expert.h"
#include "sim/object_state.h"

namespace tra::station {
namespace {

using Clock = std::chrono::steady_clock;

// the expert, noting when each decision starts so a step's wall time leaves out rendering
class TimedExpert final : public sim::Driver {
 public:
  explicit TimedExpert(std::vector<sim::ExpertStep> plan) : expert_(std::move(plan)) {}
  sim::Action act(const sim::World& world) override {
    step_started_ = Clock::now();
    return expert_.act(world);
  }
  bool finished() const override { return expert_.finished(); }
  std::string name() const override { return expert_.name(); }
  double seconds_since_step_started() const {
    return std::chrono::duration<double>(Clock::now() - step_started_).count();
  }

 private:
  sim::ScriptedExpert expert_;
  Clock::time_point step_started_;
};

}  // namespace

sim::EpisodeRecord record_expert_episode(sim::World& world, sim::Renderer& renderer,
                                         const sim::Task& task, std::uint64_t seed,
                                         const ExpertRecordingOptions& options) {
  const auto started = std::chrono::system_clock::now();
  sim::EpisodeRecord record;
  auto capture = [&](const sim::World& w, const sim::TaskProgress& progress) {
    for (const auto& camera : options.cameras) {
      record.frames[camera].push_back(
          renderer.render(w.data(), camera, options.frame_width, options.frame_height));
    }
    std::vector<std::uint8_t> met;
    for (const auto& goal : progress.sub_goals) met.push_back(goal.met);
    record.sub_goals_met.push_back(std::move(met));
    record.proprio.push_back(w.proprio());
    record.object_states.push_back(sim::object_state(w));
    if (options.on_state) options.on_state(w, progress);
  };
  // run_episode resets the world the same way; this captures the state it starts from
  world.reset(seed, task.start);
  sim::TaskMonitor monitor(task, world);
  capture(world, monitor.update(world));

  TimedExpert expert(task.expert);
  sim::EpisodeOptions episode_options;
  episode_options.stop_on_success = false;
  episode_options.on_step = [&](const sim::World& w, const sim::Action&,
                                const sim::TaskProgress& progress) {
    record.step_wall_s.push_back(expert.seconds_since_step_started());
    capture(w, progress);
  };
  sim::EpisodeResult e = sim::run_episode(world, task, expert, seed, episode_options);

  sim::EpisodeSummary& s = record.summary;
  s.id = sim::make_episode_id(started, task.scene, task.id, seed);
  s.scene = task.scene;
  s.task = task.id;
  s.instruction = task.instruction;
  s.driver = e.driver;
  s.kind = "eval";
  s.seed = seed;
  s.started_at = sim::format_utc_timestamp(started);
  s.wall_s = e.wall_s;
  s.steps = e.steps;
  s.progress = e.progress;
  s.error = e.error;
  s.cameras = options.cameras;
  if (!options.cameras.empty()) {
    s.frame_width = options.frame_width;
    s.frame_height = options.frame_height;
  }
  s.control_hz = world.options().control_hz;
  record.states = std::move(e.states);
  record.actions = std::move(e.actions);
  return record;
}

}  // namespace tra::station
