// The scripted expert's success from staged starts (sim/staged_start.h), one test per single-step
// task of each scene that asks for them and has a goal to stage: >= 85% over the first 14 seeds
// whose start is staged (7 in a scene with cloth; 24 and 12 with TRA_FULL_SWEEP=1). Some staged
// starts are the middle of a composed task (two foods in the bowl already), which the expert
// finishes less often than a clear table: put_sushi_in_bowl fails at seeds 6 and 8 of 24, so
// fewer than 14 would fail it on those two alone.

#include <gtest/gtest.h>

#include <cstdio>

#include "sim/episodes/episode.h"
#include "sim/tasks/expert.h"
#include "sim/tasks/staged_start.h"

#include "task_case.h"

namespace tra::sim {
namespace {

using test::TaskCase;

std::vector<TaskCase> staged_tasks() {
  std::vector<TaskCase> cases;
  for (const auto& name : list_scenes()) {
    if (!scene_has_tasks(name)) continue;
    const Scene scene = load_scene(name);
    if (scene.staged_starts.probability <= 0.0) continue;
    const std::vector<Task> tasks = load_tasks(scene);
    for (const auto& t : tasks) {
      if (!t.compositional && !stageable_goals(scene, t, tasks).empty()) {
        cases.push_back({name, t.id});
      }
    }
  }
  return cases;
}

class ExpertFromStagedStarts : public ::testing::TestWithParam<TaskCase> {};

TEST_P(ExpertFromStagedStarts, MeetsTheSuccessBar) {
  const Scene scene = load_scene(GetParam().scene);
  const std::vector<Task> tasks = load_tasks(scene);
  const Task task = find_task(scene, GetParam().task);
  // a cloth scene's episodes cost several times a rigid one's, and it has 14 tasks
  const int kStarts = test::has_cloth(scene) ? test::sweep_seeds(7, 12) : test::sweep_seeds(14, 24);
  constexpr double kBar = 0.85;
  World world(scene);
  int starts = 0, successes = 0;
  std::string failed;
  for (std::uint64_t seed = 0; starts < kStarts && seed < 1000; ++seed) {
    if (episode_start(scene, task, tasks, seed, true).staged_tasks.empty()) continue;
    ++starts;
    ScriptedExpert expert(task.expert);
    EpisodeOptions options;
    options.stop_on_success = false;
    options.record = false;
    options.staged_start = true;
    const EpisodeResult e = run_episode(world, task, expert, seed, options);
    ASSERT_FALSE(e.error) << "seed " << seed << ": " << *e.error;
    ASSERT_FALSE(e.staged_tasks.empty()) << "seed " << seed;
    successes += e.progress.success;
    if (!e.progress.success) {
      failed += ' ';
      failed += std::to_string(seed);
      for (std::size_t i = 0; i < e.staged_tasks.size(); ++i) {
        failed += i ? ',' : '(';
        failed += e.staged_tasks[i];
      }
      failed += ")";
    }
  }
  ASSERT_EQ(starts, kStarts);
  const double rate = static_cast<double>(successes) / kStarts;
  std::printf("| %-24s | %-30s | staged | %3d/%-3d | %5.1f%% |%s%s\n", scene.name.c_str(),
              task.id.c_str(), successes, kStarts, 100 * rate,
              failed.empty() ? "" : " failed seeds:", failed.c_str());
  EXPECT_GE(rate, kBar) << task.id << ": " << successes << "/" << kStarts
                        << "; failed seeds:" << failed;
}

INSTANTIATE_TEST_SUITE_P(EveryStagedTask, ExpertFromStagedStarts,
                         ::testing::ValuesIn(staged_tasks()),
                         test::task_case_name);

}  // namespace
}  // namespace tra::sim
