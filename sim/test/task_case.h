#pragma once

// A (scene, task) pair as the parameter of the tests run once per task, and what they ask of a
// scene.

#include <algorithm>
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

}  // namespace tra::sim::test
