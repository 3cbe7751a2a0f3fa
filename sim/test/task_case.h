#pragma once

// A (scene, task) pair as the parameter of the tests run once per task, and what they ask of a
// scene.

#include <algorithm>
#include <cstdlib>
#include <ostream>
#include <string>

#include <gtest/gtest.h>

#include "sim/scene/scene.h"

namespace tra::sim::test {

struct TaskCase {
  std::string scene;
  std::string task;
};

inline void PrintTo(const TaskCase& c, std::ostream* os) { *os << c.scene << "/" << c.task; }

/// The test's name for a case: scene__task.
inline std::string task_case_name(const ::testing::TestParamInfo<TaskCase>& param) {
  return param.param.scene + "__" + param.param.task;
}

/// Whether the scene has a cloth: its episodes cost several times a rigid scene's, so the
/// per-task sweeps run fewer of them.
inline bool has_cloth(const Scene& scene) {
  return std::any_of(scene.objects.begin(), scene.objects.end(),
                     [](const SceneObject& o) { return o.kind == ObjectKind::kCloth; });
}

/// The seeds a per-task expert sweep runs: `ci` by default, `full` when TRA_FULL_SWEEP=1 (the
/// sweep to run after changing the expert, the predicates or the physics; about 3x as long).
/// Both are the first seeds from 0, so the CI sweep is a fixed subset of the full one.
inline int sweep_seeds(int ci, int full) {
  const char* value = std::getenv("TRA_FULL_SWEEP");
  return value != nullptr && std::string(value) == "1" ? full : ci;
}

}  // namespace tra::sim::test
