#include "sim/episode.h"

#include <chrono>
#include <fstream>

#include "json_util.h"
#include "sim/error.h"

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

  world.reset(seed, task.start);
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
      world.step(action);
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

void write_episode_json(const EpisodeResult& e, const std::filesystem::path& path) {
  nlohmann::json j;
  j["format"] = "tra-episode-json/1";
  j["scene"] = e.scene;
  j["task"] = e.task;
  j["instruction"] = e.instruction;
  j["driver"] = e.driver;
  j["seed"] = e.seed;
  j["steps"] = e.steps;
  j["success"] = e.progress.success;
  j["partial"] = e.progress.partial;
  for (const auto& g : e.progress.sub_goals) {
    j["sub_goals"].push_back({{"description", g.description}, {"met", g.met}});
  }
  j["error"] = e.error ? nlohmann::json(*e.error) : nlohmann::json(nullptr);
  j["wall_s"] = e.wall_s;
  j["actions"] = e.actions;
  j["proprio"] = e.proprio;
  j["states"] = nlohmann::json::array();
  for (const auto& s : e.states) j["states"].push_back(s.values);

  std::filesystem::path temporary = path;
  temporary += ".tmp";
  {
    std::ofstream out(temporary);
    if (!out) throw InputError("episode '" + path.string() + "': cannot write " + temporary.string());
    out << j.dump();
    if (!out) throw InputError("episode '" + path.string() + "': write failed");
  }
  std::filesystem::rename(temporary, path);
}

EpisodeResult read_episode_json(const std::filesystem::path& path) {
  const auto j = json_util::read_file(path, "episode");
  const std::string context = "episode '" + path.string() + "'";
  using json_util::require;
  if (json_util::optional<std::string>(j, "format", "", context) != "tra-episode-json/1") {
    throw InputError(context + ": not a tra-episode-json/1 file");
  }
  EpisodeResult e;
  e.scene = require<std::string>(j, "scene", context);
  e.task = require<std::string>(j, "task", context);
  e.instruction = require<std::string>(j, "instruction", context);
  e.driver = require<std::string>(j, "driver", context);
  e.seed = require<std::uint64_t>(j, "seed", context);
  e.steps = require<int>(j, "steps", context);
  e.progress.success = require<bool>(j, "success", context);
  e.progress.partial = require<double>(j, "partial", context);
  e.actions = require<std::vector<Action>>(j, "actions", context);
  e.proprio = require<std::vector<Proprio>>(j, "proprio", context);
  for (const auto& s : require<std::vector<std::vector<double>>>(j, "states", context)) {
    e.states.push_back({s});
  }
  if (e.actions.size() != e.proprio.size() || e.states.size() != e.actions.size() + 1) {
    throw InputError(context + ": " + std::to_string(e.actions.size()) + " actions, " +
                     std::to_string(e.proprio.size()) + " proprio and " +
                     std::to_string(e.states.size()) + " states do not match");
  }
  return e;
}

}  // namespace tra::sim
