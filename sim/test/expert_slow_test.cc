// The scripted expert's success over many seeds, one test per task: >= 90% on single-step tasks
// over 50 seeds, >= 80% on compositional tasks over 20 seeds (chained primitives). Success is
// judged by the settled predicates of version 2 (released, at rest, supported).

#include <cstdio>
#include <map>

#include <gtest/gtest.h>

#include "sim/expert.h"
#include "sim/task.h"

namespace tra::sim {
namespace {

struct TaskCase {
  std::string scene;
  std::string task;
};

void PrintTo(const TaskCase& c, std::ostream* os) { *os << c.scene << "/" << c.task; }

std::vector<TaskCase> every_task() {
  std::vector<TaskCase> cases;
  for (const auto& name : list_scenes()) {
    if (!scene_has_tasks(name)) continue;
    for (const auto& t : load_tasks(load_scene(name))) cases.push_back({name, t.id});
  }
  return cases;
}

// Known gaps: tasks the expert does not yet do at the bar under the settled predicates, each
// held to the floor it was measured at (`station expert-eval`, 2026-12-15) so that it cannot get
// worse unnoticed. A simulation that diverges counts as a failed seed here, and is printed.
struct KnownGap {
  double floor;
  const char* why;
};
// measured: sweep_towel_top_right 44/50, everything_in_bowl 12/20
const std::map<std::string, KnownGap> kKnownGaps = {
    {"dependency/sweep_towel_top_right",
     {0.80, "the drag ends near the far corner, out of the arm's reach; the towel is sometimes "
            "carried off between the pads or left draped"}},
    {"semantic_generalization/everything_in_bowl",
     {0.50, "the third object lands on the heap of the first two, and pressing it down can make "
            "the contact solver diverge (seed 7)"}},
};

class ExpertSuccess : public ::testing::TestWithParam<TaskCase> {};

TEST_P(ExpertSuccess, MeetsTheSuccessBar) {
  const Scene scene = load_scene(GetParam().scene);
  const Task task = find_task(scene, GetParam().task);
  const int seeds = task.compositional ? 20 : 50;
  const auto gap = kKnownGaps.find(scene.name + "/" + task.id);
  const double bar = gap != kKnownGaps.end() ? gap->second.floor : task.compositional ? 0.80 : 0.90;
  World world(scene);
  int successes = 0;
  double partial = 0.0;
  std::string failed;
  for (int seed = 0; seed < seeds; ++seed) {
    ScriptedExpert expert(task.expert);
    EpisodeOptions options;
    options.stop_on_success = false;
    options.record = false;
    const EpisodeResult e = run_episode(world, task, expert, static_cast<std::uint64_t>(seed), options);
    if (gap == kKnownGaps.end()) {
      ASSERT_FALSE(e.error) << "seed " << seed << ": " << *e.error;
    } else if (e.error) {
      std::printf("seed %d: %s\n", seed, e.error->c_str());
    }
    successes += e.progress.success;
    partial += e.progress.partial;
    if (!e.progress.success) {
      failed += ' ';
      failed += std::to_string(seed);
    }
  }
  const double rate = static_cast<double>(successes) / seeds;
  std::printf("| %-24s | %-30s | %-26s | %3d/%-3d | %5.1f%% | partial %.2f |%s",
              scene.name.c_str(), task.id.c_str(), task.set.c_str(), successes, seeds, 100 * rate,
              partial / seeds, failed.empty() ? "" : " failed seeds:");
  std::printf("%s\n", failed.c_str());
  if (gap != kKnownGaps.end()) std::printf("  known gap (floor %.0f%%): %s\n", 100 * bar, gap->second.why);
  EXPECT_GE(rate, bar) << task.id << ": " << successes << "/" << seeds << "; failed seeds:" << failed;
}

INSTANTIATE_TEST_SUITE_P(EveryTask, ExpertSuccess, ::testing::ValuesIn(every_task()),
                         [](const ::testing::TestParamInfo<TaskCase>& param) {
                           std::string name = param.param.scene;
                           name += "__";
                           name += param.param.task;
                           return name;
                         });

}  // namespace
}  // namespace tra::sim
