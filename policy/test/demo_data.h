#pragma once
// Expert demonstrations recorded into a folder for the policy tests, as `station demos
// --no-frames` records them (no frames; object states stored), or with over_shoulder frames of
// a given size for pixels mode.

#include <chrono>
#include <filesystem>
#include <string>
#include <vector>

#include "sim/episodes/episode.h"
#include "sim/episodes/episode_file.h"
#include "sim/episodes/object_state.h"
#include "sim/render/renderer.h"
#include "sim/tasks/expert.h"
#include "sim/tasks/task.h"

namespace tra::policy::test {

inline void record_demos(const std::filesystem::path& dir, const std::string& scene_name,
                         const std::vector<std::string>& tasks, int per_task, int frame_size = 0) {
  std::filesystem::create_directories(dir);
  const sim::Scene scene = sim::load_scene(scene_name);
  sim::World world(scene);
  std::unique_ptr<sim::Renderer> renderer;
  if (frame_size > 0) renderer = std::make_unique<sim::Renderer>(world.model());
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
      if (renderer) {
        r.summary.cameras = {"over_shoulder"};
        r.summary.frame_width = r.summary.frame_height = frame_size;
        for (const auto& state : e.states) {
          world.restore_state(state);
          r.frames["over_shoulder"].push_back(
              renderer->render(world.data(), "over_shoulder", frame_size, frame_size));
        }
      }
      sim::write_episode_file(r, dir / (r.summary.id + ".h5"));
    }
  }
}

}  // namespace tra::policy::test
