// The scripted expert's success over many seeds, one test per task: >= 90% on single-step tasks
// over 10 seeds (30 with TRA_FULL_SWEEP=1), >= 80% on compositional tasks over 6 (12), chained
// primitives. Success is
// judged by the settled predicates of version 3 (released, at rest, supported, sunk into
// nothing). The expert and the physics are deterministic, so these are fixed seeds a regression
// shows on, not a sample that may flake; the counts keep CI's sweep of the cloth scenes (up to
// 2 s an episode) short.
// Under Bullet, every single-step task of the rigid and drawer scenes is held to the same bar on
// the same seeds; in the scenes with cloth (an episode takes Bullet 2 to 4 s) the first 5 of
// them (10), at 80%.

#include <cstdio>
#include <string>

#include <gtest/gtest.h>

#include "sim/episodes/episode.h"
#include "sim/tasks/expert.h"
#include "sim/tasks/task.h"

#include "task_case.h"

namespace tra::sim {
namespace {

using test::has_cloth;
using test::TaskCase;

std::vector<TaskCase> every_task() {
  std::vector<TaskCase> cases;
  for (const auto& name : list_scenes()) {
    if (!scene_has_tasks(name)) continue;
    for (const auto& t : load_tasks(load_scene(name))) cases.push_back({name, t.id});
  }
  return cases;
}

std::vector<TaskCase> single_step_tasks() {
  std::vector<TaskCase> cases;
  for (const TaskCase& c : every_task()) {
    if (!find_task(load_scene(c.scene), c.task).compositional) cases.push_back(c);
  }
  return cases;
}

void expect_success_bar(const TaskCase& c, Physics physics) {
  const Scene scene = load_scene(c.scene);
  const Task task = find_task(scene, c.task);
  const bool bullet_cloth = physics == Physics::kBullet && has_cloth(scene);
  const int seeds = task.compositional  ? test::sweep_seeds(6, 12)
                    : bullet_cloth      ? test::sweep_seeds(5, 10)
                                        : test::sweep_seeds(10, 30);
  const double bar = task.compositional || bullet_cloth ? 0.80 : 0.90;
  WorldOptions options;
  options.physics = physics;
  World world(scene, options);
  int successes = 0;
  double partial = 0.0;
  std::string failed;
  for (int seed = 0; seed < seeds; ++seed) {
    const EpisodeResult e =
        run_expert_episode(world, task, static_cast<std::uint64_t>(seed), /*record=*/false);
    ASSERT_FALSE(e.error) << "seed " << seed << ": " << *e.error;
    successes += e.progress.success;
    partial += e.progress.partial;
    if (!e.progress.success) {
      failed += ' ';
      failed += std::to_string(seed);
    }
  }
  const double rate = static_cast<double>(successes) / seeds;
  std::printf("| %-6s | %-24s | %-30s | %-26s | %3d/%-3d | %5.1f%% | partial %.2f |%s",
              to_string(physics).c_str(), scene.name.c_str(), task.id.c_str(), task.set.c_str(), successes,
              seeds, 100 * rate, partial / seeds, failed.empty() ? "" : " failed seeds:");
  std::printf("%s\n", failed.c_str());
  EXPECT_GE(rate, bar) << task.id << ": " << successes << "/" << seeds << "; failed seeds:" << failed;
}

class ExpertSuccess : public ::testing::TestWithParam<TaskCase> {};
TEST_P(ExpertSuccess, MeetsTheSuccessBar) { expect_success_bar(GetParam(), Physics::kMuJoCo); }
INSTANTIATE_TEST_SUITE_P(EveryTask, ExpertSuccess, ::testing::ValuesIn(every_task()),
                         test::task_case_name);

class BulletExpertSuccess : public ::testing::TestWithParam<TaskCase> {};
TEST_P(BulletExpertSuccess, MeetsTheSuccessBar) { expect_success_bar(GetParam(), Physics::kBullet); }
INSTANTIATE_TEST_SUITE_P(EverySingleStepTask, BulletExpertSuccess, ::testing::ValuesIn(single_step_tasks()),
                         test::task_case_name);

}  // namespace
}  // namespace tra::sim
