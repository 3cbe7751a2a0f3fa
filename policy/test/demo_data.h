#pragma once
// Expert demonstrations recorded into a folder for the policy tests, as `station demos
// --no-frames` records them (no frames; object states stored).

#include <chrono>
#include <filesystem>
#include <string>
#include <vector>

#include "sim/episode.h"
#include "sim/episode_file.h"
#include "sim/expert.h"
#include "sim/object_state.h"
#include "sim/task.h"

namespace tra::policy::test {

inline void record_demos(const std::filesystem::path& dir, const std::string& scene_name,
                         const std::vector<std::string>& tasks, int per_task) {
  std::filesystem::create_directories(dir);
  const sim::Scene scene = sim::load_scene(scene_name);
  sim::World world(scene);
  for (const auto& id : tasks) {
    const sim::Task task = sim::find_task(scene, id);
    for (int seed = 0; seed < per_task; ++seed) {
      const sim::EpisodeResult e = sim::run_expert_episode(world, task, seed);
      sim::EpisodeRecord r;
      r.summary = sim::summarise_episode(e, "demo", std::chrono::system_clock::now());
      r.states = e.states;
      r.actions = e.actions;
      r.proprio = e.proprio;
      r.proprio.push_back(world.proprio());  // the result's proprio stops before the last state
      r.step_wall_s.assign(static_cast<std::size_t>(e.steps), 0.0);
      r.sub_goals_met.assign(static_cast<std::size_t>(e.steps) + 1,
                             std::vector<std::uint8_t>(e.progress.sub_goals.size(), 0));
      r.object_states = sim::object_states_of(world, e.states);
      sim::write_episode_file(r, dir / (r.summary.id + ".h5"));
    }
  }
}

}  // namespace tra::policy::test
