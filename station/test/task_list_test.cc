// Task lists as `demos --tasks`, `train --tasks` and `policy-eval --tasks` read them.

#include <gtest/gtest.h>

#include <stdexcept>
#include <string>
#include <vector>

#include "base/task_list.h"
#include "sim/scene/scene.h"
#include "sim/tasks/task.h"

namespace tra::station {
namespace {

std::string problem_of(const std::string& text, const sim::Scene& scene, TaskKinds kinds) {
  try {
    parse_task_list("tasks", text, scene, kinds);
  } catch (const std::invalid_argument& e) {
    return e.what();
  }
  return "";
}

TEST(TaskList, TrainingIsEverySingleStepTaskInTheScenesOrder) {
  const sim::Scene scene = sim::load_scene("semantic_generalization");
  std::vector<std::string> expected;
  for (const sim::Task& task : sim::load_tasks(scene)) {
    if (!task.compositional) expected.push_back(task.id);
  }
  ASSERT_FALSE(expected.empty());
  EXPECT_EQ(task_ids(parse_task_list("tasks", "training", scene, TaskKinds::kSingleStep)),
            expected);
}

TEST(TaskList, IdsComeInTheOrderGiven) {
  const sim::Scene scene = sim::load_scene("drawer");
  EXPECT_EQ(task_ids(parse_task_list("tasks", "close_drawer,open_drawer", scene, TaskKinds::kAny)),
            (std::vector<std::string>{"close_drawer", "open_drawer"}));
}

TEST(TaskList, ProblemsNameTheFlagAndTheItem) {
  const sim::Scene drawer = sim::load_scene("drawer");
  EXPECT_EQ(
      problem_of("open_drawer,,close_drawer", drawer, TaskKinds::kAny),
      "--tasks: expected 'training' or ids separated by commas, got 'open_drawer,,close_drawer'");
  EXPECT_EQ(problem_of("open_drawer,open_drawer", drawer, TaskKinds::kAny),
            "--tasks: task 'open_drawer' is listed twice");
  EXPECT_NE(problem_of("open_drawer,fly", drawer, TaskKinds::kAny)
                .find("--tasks: scene 'drawer': unknown task 'fly'"),
            std::string::npos);
  const sim::Scene semantic = sim::load_scene("semantic_generalization");
  EXPECT_EQ(problem_of("everything_in_bowl", semantic, TaskKinds::kAny), "");
  EXPECT_NE(problem_of("everything_in_bowl", semantic, TaskKinds::kSingleStep)
                .find("--tasks: task 'everything_in_bowl' is compositional"),
            std::string::npos);
}

TEST(TaskList, WithoutASceneIdsStayAsWrittenAndTrainingIsRefused) {
  EXPECT_EQ(parse_task_ids("tasks", "b,a"), (std::vector<std::string>{"b", "a"}));
  EXPECT_THROW(parse_task_ids("tasks", "training"), std::invalid_argument);
  EXPECT_THROW(parse_task_ids("tasks", "a,"), std::invalid_argument);
  EXPECT_THROW(parse_task_ids("tasks", "a,a"), std::invalid_argument);
}

}  // namespace
}  // namespace tra::station
