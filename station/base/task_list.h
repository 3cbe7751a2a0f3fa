#pragma once
// Task lists as the commands take them (`demos --tasks`, `train --tasks`, `policy-eval --tasks`):
// one reading, one set of errors.

#include <string>
#include <vector>

#include "sim/scene/scene.h"
#include "sim/tasks/task.h"

namespace tra::station {

/// Which tasks a list admits.
enum class TaskKinds {
  kAny,
  kSingleStep,  ///< a compositional task is refused: it never enters a training set
};

/// The tasks `--flag TEXT` names in `scene`: "training" (every single-step task, in the scene's
/// order) or task ids separated by commas, each once, in the order given. Throws
/// std::invalid_argument starting "--flag: " and naming what is wrong: an empty item, an id
/// listed twice, an unknown id (with the scene's tasks), a compositional task under kSingleStep,
/// a scene without single-step tasks.
std::vector<sim::Task> parse_task_list(const std::string& flag, const std::string& text,
                                       const sim::Scene& scene, TaskKinds kinds);

/// The ids of a list read without a scene (data of any scene): as written, each once, none
/// empty; "training" needs a scene and is refused. Throws std::invalid_argument as above.
std::vector<std::string> parse_task_ids(const std::string& flag, const std::string& text);

/// The ids of `tasks`, in order.
std::vector<std::string> task_ids(const std::vector<sim::Task>& tasks);

}  // namespace tra::station
