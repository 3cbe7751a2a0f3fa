#include "base/task_list.h"

#include <set>
#include <stdexcept>

#include "sim/base/error.h"

namespace tra::station {

std::vector<std::string> parse_task_ids(const std::string& flag, const std::string& text) {
  if (text == "training") {
    throw std::invalid_argument("--" + flag +
                                " training: the training set is a scene's; give --scene");
  }
  std::vector<std::string> ids;
  std::set<std::string> seen;
  std::size_t begin = 0;
  while (true) {
    const std::size_t comma = text.find(',', begin);
    std::string id = text.substr(begin, comma == std::string::npos ? comma : comma - begin);
    if (id.empty()) {
      throw std::invalid_argument(
          "--" + flag + ": expected 'training' or ids separated by commas, got '" + text + "'");
    }
    if (!seen.insert(id).second) {
      throw std::invalid_argument("--" + flag + ": task '" + id + "' is listed twice");
    }
    ids.push_back(std::move(id));
    if (comma == std::string::npos) return ids;
    begin = comma + 1;
  }
}

std::vector<sim::Task> parse_task_list(const std::string& flag, const std::string& text,
                                       const sim::Scene& scene, TaskKinds kinds) {
  std::vector<sim::Task> selected;
  if (text == "training") {
    for (sim::Task& task : sim::load_tasks(scene)) {
      if (!task.compositional) selected.push_back(std::move(task));
    }
    if (selected.empty()) {
      throw std::invalid_argument("--" + flag + " training: scene '" + scene.name +
                                  "' has no single-step tasks");
    }
    return selected;
  }
  for (const std::string& id : parse_task_ids(flag, text)) {
    try {
      selected.push_back(sim::find_task(scene, id));
    } catch (const sim::InputError& e) {
      throw std::invalid_argument("--" + flag + ": " + e.what());
    }
    if (kinds == TaskKinds::kSingleStep && selected.back().compositional) {
      throw std::invalid_argument("--" + flag + ": task '" + id +
                                  "' is compositional: compositional tasks never enter a training "
                                  "set");
    }
  }
  return selected;
}

std::vector<std::string> task_ids(const std::vector<sim::Task>& tasks) {
  std::vector<std::string> ids;
  ids.reserve(tasks.size());
  for (const sim::Task& task : tasks) ids.push_back(task.id);
  return ids;
}

}  // namespace tra::station
