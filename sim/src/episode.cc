#include "sim/episode.h"

#include <chrono>

#include "sim/error.h"
#include "sim/staged_start.h"

namespace tra::sim {

EpisodeResult run_episode(World& world, const Task& task, Driver& driver, std::uint64_t seed,
                          const EpisodeOptions& options) {
  const auto start = std::chrono::steady_clock::now();
  EpisodeResult result;
  result.scene = task.scene;
  result.task = task.id;
  result.instruction = task.instruction;
  result.driver = driver.name();
  result.seed = seed;

  if (options.staged_start) {
    EpisodeStart staged =
        episode_start(world.scene(), task, load_tasks(world.scene()), seed, /*staged=*/true);
    result.staged_tasks = std::move(staged.staged_tasks);
    world.reset(seed, staged.conditions);
  } else {
    world.reset(seed, task.start);
  }
  TaskMonitor monitor(task, world);
  result.progress = monitor.update(world);
  const int limit = options.step_limit > 0 ? options.step_limit : task.step_limit;
  if (options.record) result.states.push_back(world.save_state());

  while (world.step_index() < limit && !driver.finished()) {
    const Action action = driver.act(world);
    if (driver.finished()) break;
    if (options.record) {
      result.actions.push_back(action);
      result.proprio.push_back(world.proprio());
    }
    try {
      if (options.on_substep) {
        world.step(action, [&](int substep) { options.on_substep(world, substep); });
      } else {
        world.step(action);
      }
    } catch (const SimulationError& e) {
      result.error = e.what();
      if (options.record) {  // the action that diverged was never applied
        result.actions.pop_back();
        result.proprio.pop_back();
      }
      break;
    }
    result.progress = monitor.update(world);
    if (options.record) result.states.push_back(world.save_state());
    if (options.on_step) options.on_step(world, action, result.progress);
    if (options.stop_on_success && result.progress.success) break;
  }
  result.steps = world.step_index();
  result.wall_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  return result;
}

}  // namespace tra::sim
