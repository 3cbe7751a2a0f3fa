#include "sim/episodes/episode.h"

#include <chrono>

#include "sim/base/error.h"
#include "sim/tasks/expert.h"
#include "sim/tasks/staged_start.h"

namespace tra::sim {
namespace {

// EpisodeOptions::staged_by_expert: the expert does each staged task in turn; returns those whose
// goal holds once it has finished them all. Throws SimulationError as World::step does.
std::vector<std::string> stage_by_expert(World& world, const std::vector<std::string>& staged,
                                         std::optional<std::uint64_t> placement_seed) {
  std::vector<TaskMonitor> monitors;
  for (const auto& id : staged) monitors.emplace_back(find_task(world.scene(), id), world);
  for (std::size_t i = 0; i < monitors.size(); ++i) {
    const TaskMonitor& monitor = monitors[i];
    ScriptedExpert expert(monitor.task().expert,
                          placement_seed ? std::optional<std::uint64_t>(*placement_seed + 1 + i)
                                         : std::nullopt);
    for (int step = 0; step < 4 * monitor.task().step_limit; ++step) {
      const Action action = expert.act(world);
      if (expert.finished()) break;
      world.step(action);
    }
  }
  std::vector<std::string> reached;
  for (auto& monitor : monitors) {
    if (monitor.update(world).partial == 1.0) reached.push_back(monitor.task().id);
  }
  world.restart_step_count();
  return reached;
}

}  // namespace

EpisodeStart start_of_episode(const Scene& scene, const Task& task, std::uint64_t seed,
                              const EpisodeOptions& options) {
  EpisodeStart start;
  if (options.staged_start || options.staged_by_expert) {
    const std::vector<Task> scene_tasks = load_tasks(scene);
    start = episode_start(scene, task, scene_tasks, seed, /*staged=*/true,
                          options.staged_by_expert ? StagedBy::kExpert : StagedBy::kPlacement);
    // the expert sets the goals up from the task's own start, and leaves the arm where it does
    if (options.staged_by_expert && !start.staged_tasks.empty()) {
      start = expert_staging_start(scene, task, scene_tasks, start);
      if (!start.staged_tasks.empty()) return start;
    }
  } else {
    start.conditions = task.start;
  }
  start.conditions.arm_position = draw_arm_start(seed, options.arm_start_probability);
  return start;
}

EpisodeResult run_episode(World& world, const Task& task, Driver& driver, std::uint64_t seed,
                          const EpisodeOptions& options) {
  const auto start = std::chrono::steady_clock::now();
  EpisodeResult result;
  result.scene = task.scene;
  result.task = task.id;
  result.instruction = task.instruction;
  result.driver = driver.name();
  result.seed = seed;

  EpisodeStart start_conditions = start_of_episode(world.scene(), task, seed, options);
  result.staged_tasks = std::move(start_conditions.staged_tasks);
  world.reset(seed, start_conditions.conditions);
  if (options.staged_by_expert && !result.staged_tasks.empty()) {
    try {
      result.staged_tasks =
          stage_by_expert(world, result.staged_tasks,
                          options.random_placement ? std::optional<std::uint64_t>(seed) : std::nullopt);
      result.staged_by_expert = true;
    } catch (const SimulationError& e) {
      result.error = "setting up the staged start: " + std::string(e.what());
      result.wall_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
      return result;
    }
  }
  result.arm_started_away = world.arm_started_away();
  TaskMonitor monitor(task, world);
  result.progress = monitor.update(world);
  const int limit = options.step_limit > 0 ? options.step_limit : task.step_limit;
  if (options.record) result.states.push_back(world.save_state());
  if (options.on_start) options.on_start(world, result.progress);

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

EpisodeResult run_expert_episode(World& world, const Task& task, std::uint64_t seed, bool record,
                                 const EpisodeOptions& start) {
  ScriptedExpert expert(task.expert);
  EpisodeOptions options;
  options.staged_start = start.staged_start;
  options.staged_by_expert = start.staged_by_expert;
  options.random_placement = start.random_placement;
  options.arm_start_probability = start.arm_start_probability;
  options.stop_on_success = false;
  options.record = record;
  return run_episode(world, task, expert, seed, options);
}

}  // namespace tra::sim
