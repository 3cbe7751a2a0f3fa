#pragma once

// A (scene, task) pair as the parameter of the tests run once per task.

#include <ostream>
#include <string>

#include <gtest/gtest.h>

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

}  // namespace tra::sim::test
