#include "eval/suite.h"

#include <algorithm>

#include "sim/base/error.h"
#include "sim/scene/scene.h"
#include "sim/tasks/task.h"

namespace tra::station::eval {

namespace {

// the paper's scenes in the order of its table
constexpr const char* kPaperScenes[] = {"drawer", "task_generalization",
                                        "semantic_generalization", "dependency"};

std::vector<SuiteTask> tasks_of(const std::string& scene_name) {
  const sim::Scene scene = sim::load_scene(scene_name);
  std::vector<SuiteTask> out;
  for (const sim::Task& t : sim::load_tasks(scene)) {
    out.push_back({scene_name, t.id, t.set, t.compositional, t.instruction, t.paraphrases});
  }
  return out;
}

std::vector<SuiteTask> every_task() {
  std::vector<SuiteTask> out;
  for (const std::string& scene : sim::list_scenes()) {
    if (!sim::scene_has_tasks(scene)) continue;
    for (SuiteTask& t : tasks_of(scene)) out.push_back(std::move(t));
  }
  return out;
}

std::vector<SuiteTask> paper_tasks(bool compositional_sets) {
  std::vector<SuiteTask> out;
  for (const char* scene : kPaperScenes) {
    for (SuiteTask& t : tasks_of(scene)) {
      const bool one_step = t.set == "A one-step";
      if (one_step || (compositional_sets && t.compositional)) out.push_back(std::move(t));
    }
  }
  return out;
}

std::vector<SuiteTask> named_task(const std::string& name, const std::vector<SuiteTask>& all) {
  const auto colon = name.find(':');
  if (colon != std::string::npos) {
    const std::string scene = name.substr(0, colon), task = name.substr(colon + 1);
    const sim::Scene loaded = sim::load_scene(scene);  // names an unknown scene
    (void)sim::find_task(loaded, task);                // lists the scene's tasks
    for (const SuiteTask& t : all) {
      if (t.scene == scene && t.task == task) return {t};
    }
    throw sim::InputError("--suite '" + name + "': scene '" + scene + "' has no tasks file");
  }
  std::vector<SuiteTask> found;
  for (const SuiteTask& t : all) {
    if (t.task == name) found.push_back(t);
  }
  if (found.size() == 1) return found;
  if (found.empty()) {
    throw sim::InputError("--suite '" + name +
                          "': no such suite or task (suites: compositional, one-step, training; "
                          "or a task as SCENE:TASK, e.g. drawer:open_drawer)");
  }
  std::string scenes;
  for (const SuiteTask& t : found) scenes += (scenes.empty() ? "" : ", ") + t.scene + ":" + name;
  throw sim::InputError("--suite '" + name + "': several scenes have this task; name one (" +
                        scenes + ")");
}

}  // namespace

std::vector<SuiteTask> resolve_suite(const std::vector<std::string>& names) {
  if (names.empty()) throw sim::InputError("--suite: name a suite or at least one task");
  const std::vector<SuiteTask> all = every_task();
  std::vector<SuiteTask> out;
  auto add = [&out](const SuiteTask& t) {
    const bool seen = std::any_of(out.begin(), out.end(), [&](const SuiteTask& o) {
      return o.scene == t.scene && o.task == t.task;
    });
    if (!seen) out.push_back(t);
  };
  for (const std::string& name : names) {
    std::vector<SuiteTask> chosen;
    if (name == "compositional") {
      chosen = paper_tasks(true);
    } else if (name == "one-step") {
      chosen = paper_tasks(false);
    } else if (name == "training") {
      for (const SuiteTask& t : all) {
        if (!t.compositional) chosen.push_back(t);
      }
    } else {
      chosen = named_task(name, all);
    }
    for (const SuiteTask& t : chosen) add(t);
  }
  return out;
}

}  // namespace tra::station::eval
