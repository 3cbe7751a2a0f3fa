// Staged starts (sim/staged_start.h): other objects already where the scene's other single-step
// tasks leave them, the episode's own task still to do; off, every start is what it was.

#include "sim/tasks/staged_start.h"

#include <gtest/gtest.h>
#include <unistd.h>

#include <algorithm>
#include <filesystem>
#include <fstream>
#include <map>
#include <set>

#include "sim/base/error.h"
#include "sim/episodes/episode.h"
#include "sim/tasks/task.h"

#include "staged_by_expert.h"

namespace tra::sim {
namespace {

// the scenes whose manifests ask for staged starts
const std::vector<std::string> kStagedScenes = {"semantic_generalization", "drawer"};

// the first `count` seeds from 0 whose start of `task` is staged
std::vector<std::uint64_t> staged_seeds(const Scene& scene, const Task& task,
                                        const std::vector<Task>& tasks, int count) {
  std::vector<std::uint64_t> seeds;
  for (std::uint64_t seed = 0; seeds.size() < static_cast<std::size_t>(count) && seed < 1000;
       ++seed) {
    if (!episode_start(scene, task, tasks, seed, true).staged_tasks.empty()) seeds.push_back(seed);
  }
  return seeds;
}

const Task& task_named(const std::vector<Task>& tasks, const std::string& id) {
  for (const auto& t : tasks) {
    if (t.id == id) return t;
  }
  throw InputError("no task '" + id + "'");
}

// The ids of the tasks whose goals a staged start of task `id` may set up, in the scene's order.
std::vector<std::string> stageable_ids(const Scene& scene, const std::vector<Task>& tasks,
                                       const std::string& id) {
  std::vector<std::string> ids;
  for (const Task* t : stageable_goals(scene, task_named(tasks, id), tasks)) ids.push_back(t->id);
  return ids;
}

class StagedScene : public ::testing::TestWithParam<std::string> {
 protected:
  Scene scene_ = load_scene(GetParam());
  std::vector<Task> tasks_ = load_tasks(scene_);
  World world_{scene_};

  std::vector<const Task*> single_step_tasks() const {
    std::vector<const Task*> result;
    for (const auto& t : tasks_) {
      if (!t.compositional) result.push_back(&t);
    }
    return result;
  }
};

TEST_P(StagedScene, TheManifestAsksForStagedStarts) {
  EXPECT_GT(scene_.staged_starts.probability, 0.0);
  EXPECT_GE(scene_.staged_starts.max_goals, 1);
}

TEST_P(StagedScene, TheSameSeedGivesTheSameStagedStart) {
  for (const Task* task : single_step_tasks()) {
    for (std::uint64_t seed : staged_seeds(scene_, *task, tasks_, 3)) {
      const EpisodeStart first = episode_start(scene_, *task, tasks_, seed, true);
      const EpisodeStart again = episode_start(scene_, *task, tasks_, seed, true);
      EXPECT_EQ(first.staged_tasks, again.staged_tasks) << task->id << " seed " << seed;
      world_.reset(seed, first.conditions);
      const WorldState state = world_.save_state();
      world_.reset(seed + 1, episode_start(scene_, *task, tasks_, seed + 1, true).conditions);
      world_.reset(seed, again.conditions);
      EXPECT_EQ(world_.save_state(), state) << task->id << " seed " << seed;
    }
  }
}

TEST_P(StagedScene, TheEpisodesOwnTaskIsStillToDoAndWhatItMovesIsNotStaged) {
  for (const Task* task : single_step_tasks()) {
    // what the task moves: its expert's objects
    std::set<std::string> own;
    for (const auto& s : task->expert) own.insert(s.object);
    Predicate not_done;
    not_done.type = Predicate::Type::kNot;
    not_done.children = {task->success};
    for (std::uint64_t seed : staged_seeds(scene_, *task, tasks_, 6)) {
      const EpisodeStart start = episode_start(scene_, *task, tasks_, seed, true);
      for (const auto& staged : start.conditions.staged) {
        EXPECT_EQ(own.count(staged.object), 0u)
            << task->id << " seed " << seed << " stages " << staged.object;
      }
      world_.reset(seed, start.conditions);
      const StartPositions at_start = start_positions(world_);
      std::string why;
      EXPECT_FALSE(goal_holds(task->success, world_, at_start)) << task->id << " seed " << seed;
      // not even unsettled: its object is not in or on its target, its drawer not where it goes
      EXPECT_TRUE(goal_holds(not_done, world_, at_start, &why))
          << task->id << " seed " << seed << ": " << why;
    }
  }
}

TEST_P(StagedScene, TheStagedGoalsHoldAtTheStartSettled) {
  int staged_goals = 0;
  for (const Task* task : single_step_tasks()) {
    for (std::uint64_t seed : staged_seeds(scene_, *task, tasks_, 6)) {
      const EpisodeStart start = episode_start(scene_, *task, tasks_, seed, true);
      ASSERT_FALSE(start.staged_tasks.empty());
      world_.reset(seed, start.conditions);
      const StartPositions at_start = start_positions(world_);
      for (const auto& id : start.staged_tasks) {
        // released, at rest and supported by its target, as a success is judged
        std::string why;
        EXPECT_TRUE(goal_holds(task_named(tasks_, id).success, world_, at_start, &why))
            << task->id << " seed " << seed << ": staged " << id << ": " << why;
        ++staged_goals;
      }
    }
  }
  EXPECT_GT(staged_goals, 0);
}

TEST_P(StagedScene, StagedObjectsPenetrateNothing) {
  const mjModel* m = world_.model();
  for (const Task* task : single_step_tasks()) {
    for (std::uint64_t seed : staged_seeds(scene_, *task, tasks_, 3)) {
      const EpisodeStart start = episode_start(scene_, *task, tasks_, seed, true);
      world_.reset(seed, start.conditions);
      const mjData* d = world_.data();
      for (const auto& staged : start.conditions.staged) {
        const int body = world_.object_bodies(staged.object).front();
        for (int i = 0; i < d->ncon; ++i) {
          const mjContact& c = d->contact[i];
          if (m->geom_bodyid[c.geom1] != body && m->geom_bodyid[c.geom2] != body) continue;
          EXPECT_GT(c.dist, -0.002) << task->id << " seed " << seed << ": " << staged.object
                                    << " inside geom " << c.geom1 << " / " << c.geom2;
        }
      }
    }
  }
}

TEST_P(StagedScene, StagedStartsComeWithTheManifestsProbabilityAndUpToItsGoals) {
  const Task& task = *single_step_tasks().front();
  const int seeds = 400;
  int staged = 0;
  std::set<std::size_t> counts;
  for (std::uint64_t seed = 0; seed < seeds; ++seed) {
    const EpisodeStart start = episode_start(scene_, task, tasks_, seed, true);
    if (start.staged_tasks.empty()) continue;
    ++staged;
    counts.insert(start.staged_tasks.size());
  }
  EXPECT_NEAR(static_cast<double>(staged) / seeds, scene_.staged_starts.probability, 0.08);
  ASSERT_FALSE(counts.empty());
  EXPECT_EQ(*counts.begin(), 1u);
  EXPECT_EQ(*counts.rbegin(), static_cast<std::size_t>(scene_.staged_starts.max_goals));
}

TEST_P(StagedScene, OffTheStartIsTheTasksOwnBitForBit) {
  // a driver with nothing to do: run_episode only resets
  class Idle final : public Driver {
   public:
    Action act(const World&) override { return {0, 0, 0, 0, 0, 0, 1}; }
    bool finished() const override { return true; }
    std::string name() const override { return "idle"; }
  } idle;
  for (const Task* task : single_step_tasks()) {
    for (std::uint64_t seed : {0, 1, 2}) {
      world_.reset(seed, task->start);
      const WorldState ordinary = world_.save_state();

      const EpisodeStart off = episode_start(scene_, *task, tasks_, seed, false);
      EXPECT_TRUE(off.staged_tasks.empty());
      EXPECT_TRUE(off.conditions.staged.empty());
      EXPECT_EQ(off.conditions.joints, task->start.joints);
      EXPECT_EQ(off.conditions.keep_clear.size(), task->start.keep_clear.size());
      world_.reset(seed, off.conditions);
      EXPECT_EQ(world_.save_state(), ordinary) << task->id << " seed " << seed;

      const EpisodeResult by_default = run_episode(world_, *task, idle, seed);
      ASSERT_EQ(by_default.states.size(), 1u);
      EXPECT_EQ(by_default.states.front(), ordinary) << task->id << " seed " << seed;
      EXPECT_TRUE(by_default.staged_tasks.empty());
    }
    // asked for, a seed whose draw does not come up starts as the ordinary start does
    for (std::uint64_t seed = 0; seed < 20; ++seed) {
      const EpisodeStart on = episode_start(scene_, *task, tasks_, seed, true);
      if (!on.staged_tasks.empty()) continue;
      world_.reset(seed, task->start);
      const WorldState ordinary = world_.save_state();
      world_.reset(seed, on.conditions);
      EXPECT_EQ(world_.save_state(), ordinary) << task->id << " seed " << seed;
      break;
    }
  }
}

TEST(StagedStartOff, TheKitchensStartIsWhereItWasBeforeStagedStartsExisted) {
  // object centres of semantic_generalization / put_sushi_in_bowl, seed 3, as the build before
  // staged starts reset it (m); a seed whose start is staged when asked for
  const std::map<std::string, Eigen::Vector3d> before = {
      {"bowl", {0.255237, 0.048805, -0.063552}},   {"plate", {0.233987, -0.161621, -0.076032}},
      {"banana", {0.281147, 0.210791, -0.064439}}, {"corn", {0.402713, 0.010165, -0.064063}},
      {"sushi", {0.407206, 0.139805, -0.068277}},  {"mushroom", {0.184437, 0.169558, -0.059262}}};
  const Scene scene = load_scene("semantic_generalization");
  const std::vector<Task> tasks = load_tasks(scene);
  const Task& task = task_named(tasks, "put_sushi_in_bowl");
  ASSERT_FALSE(episode_start(scene, task, tasks, 3, true).staged_tasks.empty());
  World world(scene);
  world.reset(3, episode_start(scene, task, tasks, 3, false).conditions);
  EXPECT_NEAR(world.time_s(), WorldOptions{}.settle_s, 1e-9);  // settled no longer than before
  for (const auto& [name, position] : before) {
    EXPECT_LT((object_centre(world, name) - position).norm(), 1e-5) << name;
  }
}

TEST_P(StagedScene, AStagedEpisodeRecordsWhatItStagedAndStartsFromIt) {
  class Idle final : public Driver {
   public:
    Action act(const World&) override { return {0, 0, 0, 0, 0, 0, 1}; }
    bool finished() const override { return true; }
    std::string name() const override { return "idle"; }
  } idle;
  for (const Task* task : single_step_tasks()) {
    const auto seeds = staged_seeds(scene_, *task, tasks_, 1);
    if (seeds.empty()) continue;
    const EpisodeStart start = episode_start(scene_, *task, tasks_, seeds[0], true);
    world_.reset(seeds[0], start.conditions);
    const WorldState staged = world_.save_state();
    EpisodeOptions options;
    options.staged_start = true;
    const EpisodeResult e = run_episode(world_, *task, idle, seeds[0], options);
    EXPECT_EQ(e.staged_tasks, start.staged_tasks) << task->id;
    ASSERT_EQ(e.states.size(), 1u);
    EXPECT_EQ(e.states.front(), staged) << task->id;
  }
}

INSTANTIATE_TEST_SUITE_P(Scenes, StagedScene, ::testing::ValuesIn(kStagedScenes));

// --- what may be staged for which task ---

TEST(StageableGoals, InTheKitchenEveryOtherFoodsGoalButNotTheTasksOwnFood) {
  const Scene scene = load_scene("semantic_generalization");
  const std::vector<Task> tasks = load_tasks(scene);
  EXPECT_EQ(stageable_ids(scene, tasks, "put_sushi_in_bowl"),
            (std::vector<std::string>{"put_corn_in_bowl", "put_corn_on_plate", "put_banana_in_bowl",
                                      "put_banana_on_plate", "put_mushroom_in_bowl",
                                      "put_mushroom_on_plate"}));
}

TEST(StageableGoals, AtTheDrawerTheMushroomGoesInUnlessItIsTheTasksOwnOrTheDrawerIsFixed) {
  const Scene scene = load_scene("drawer");
  const std::vector<Task> tasks = load_tasks(scene);
  auto ids_for = [&](const std::string& id) { return stageable_ids(scene, tasks, id); };
  EXPECT_EQ(ids_for("open_drawer"), std::vector<std::string>{"put_mushroom_in_drawer"});
  EXPECT_EQ(ids_for("close_drawer"), std::vector<std::string>{"put_mushroom_in_drawer"});
  // its own mushroom, and a drawer its start opens: nothing else there is to stage
  EXPECT_TRUE(ids_for("put_mushroom_in_drawer").empty());
}

TEST(StageableGoals, ADrawerOpenedAndAnObjectPutInAnAreaAreStaged) {
  // the dependency scene's pepper goes to a corner; the drawer opens for another task
  const Scene scene = load_scene("dependency");
  const std::vector<Task> tasks = load_tasks(scene);
  const std::vector<std::string> ids = stageable_ids(scene, tasks, "put_corn_on_plate");
  EXPECT_EQ(std::set<std::string>(ids.begin(), ids.end()),
            (std::set<std::string>{"open_drawer", "take_mushroom_out_of_drawer",
                                   "move_pepper_bottom_right", "put_sushi_in_pot"}));
}

TEST(StageableGoals, NothingIsPutOnATowelThatTheTaskSweeps) {
  const Scene scene = load_scene("task_generalization");
  const std::vector<Task> tasks = load_tasks(scene);
  const std::vector<std::string> ids = stageable_ids(scene, tasks, "sweep_towel_a_right");
  EXPECT_EQ(std::set<std::string>(ids.begin(), ids.end()),
            (std::set<std::string>{"put_spoon_a_on_plate_a", "put_spoon_a_on_plate_b",
                                   "put_spoon_a_on_towel_b", "put_spoon_b_on_plate_a",
                                   "put_spoon_b_on_plate_b", "put_spoon_b_on_towel_b"}));
}

TEST(EpisodeStart, AnObjectGoesToATableAreaOnlyWhenNoOtherAreaIsKeptClear) {
  // the pepper's corner and the mushroom's spot on the table are areas; the towel's task keeps
  // its own destination clear
  Scene scene = load_scene("dependency");
  scene.staged_starts = {1.0, 2};
  const std::vector<Task> tasks = load_tasks(scene);
  for (const auto& id : {"put_corn_on_plate", "sweep_towel_top_right"}) {
    const Task& task = task_named(tasks, id);
    for (std::uint64_t seed = 0; seed < 100; ++seed) {
      const EpisodeStart start = episode_start(scene, task, tasks, seed, true);
      int areas = 0;
      for (const auto& staged : start.conditions.staged) areas += staged.area ? 1 : 0;
      EXPECT_LE(start.conditions.keep_clear.size(), 1u) << id << " seed " << seed;
      if (!task.start.keep_clear.empty()) {
        EXPECT_EQ(areas, 0) << id << " seed " << seed;
      }
    }
  }
}

TEST(EpisodeStart, GoalsNeverShareAnObjectAndASurfaceHoldsOnlyWhatFitsSideBySide) {
  const Scene scene = load_scene("semantic_generalization");
  const std::vector<Task> tasks = load_tasks(scene);
  for (const auto& task : tasks) {
    if (task.compositional) continue;
    for (std::uint64_t seed = 0; seed < 200; ++seed) {
      const EpisodeStart start = episode_start(scene, task, tasks, seed, true);
      std::set<std::string> objects;
      std::map<std::string, double> on;
      for (const auto& s : task.expert) {
        if (!s.target.empty() && scene.object(s.target).kind == ObjectKind::kSurface) {
          on[s.target] += scene.object(s.object).radius_m;
        }
      }
      for (const auto& staged : start.conditions.staged) {
        EXPECT_TRUE(objects.insert(staged.object).second) << task.id << " seed " << seed;
        if (scene.object(staged.target).kind == ObjectKind::kSurface) {
          on[staged.target] += scene.object(staged.object).radius_m;
        }
      }
      for (const auto& [surface, radii] : on) {
        EXPECT_LE(radii, scene.object(surface).radius_m + 1e-12) << task.id << " seed " << seed;
      }
    }
  }
}

TEST(EpisodeStart, AtASceneWithoutStagedStartsAskingChangesNothing) {
  Scene scene = load_scene("task_generalization");
  scene.staged_starts = {};  // as a manifest without staged_starts reads
  const std::vector<Task> tasks = load_tasks(scene);
  for (std::uint64_t seed = 0; seed < 50; ++seed) {
    for (StagedBy by : {StagedBy::kPlacement, StagedBy::kExpert}) {
      const EpisodeStart start = episode_start(scene, tasks.front(), tasks, seed, true, by);
      EXPECT_TRUE(start.staged_tasks.empty());
      EXPECT_TRUE(start.conditions.staged.empty());
    }
  }
}

// --- goals only the expert sets up: a towel swept, a cloth corner folded ---

std::set<std::string> stageable_set(const Scene& scene, const std::vector<Task>& tasks,
                                    const std::string& id, StagedBy by) {
  std::set<std::string> ids;
  for (const Task* t : stageable_goals(scene, task_named(tasks, id), tasks, by)) ids.insert(t->id);
  return ids;
}

TEST(ExpertOnlyGoals, TheOtherCornersFoldsAndTheTowelsSweepsAreStagedOnlyByTheExpert) {
  const Scene scene = load_scene("task_generalization");
  ASSERT_TRUE(scene.staged_starts.expert_only_goals);
  const std::vector<Task> tasks = load_tasks(scene);
  const std::set<std::string> placed =
      stageable_set(scene, tasks, "fold_cloth_corner_0_4", StagedBy::kPlacement);
  const std::set<std::string> by_expert =
      stageable_set(scene, tasks, "fold_cloth_corner_0_4", StagedBy::kExpert);
  for (const auto& id : {"fold_cloth_corner_0_0", "fold_cloth_corner_4_0", "fold_cloth_corner_4_4",
                         "sweep_towel_a_right", "sweep_towel_b_right"}) {
    EXPECT_EQ(placed.count(id), 0u) << id;
    EXPECT_EQ(by_expert.count(id), 1u) << id;
  }
  EXPECT_EQ(by_expert.count("fold_cloth_corner_0_4"), 0u) << "its own corner";
  for (const auto& id : placed) EXPECT_EQ(by_expert.count(id), 1u) << id;

  // a towel's sweep gets the other towel's, and no fold of the cloth its start puts aside
  EXPECT_EQ(stageable_set(scene, tasks, "sweep_towel_a_right", StagedBy::kExpert),
            (std::set<std::string>{"put_spoon_a_on_plate_a", "put_spoon_a_on_plate_b",
                                   "put_spoon_a_on_towel_b", "put_spoon_b_on_plate_a",
                                   "put_spoon_b_on_plate_b", "put_spoon_b_on_towel_b",
                                   "sweep_towel_b_right"}));
}

TEST(ExpertOnlyGoals, ASceneThatDoesNotAskForThemStagesWhatAPlacedStartStages) {
  const Scene scene = load_scene("dependency");
  ASSERT_FALSE(scene.staged_starts.expert_only_goals);
  const std::vector<Task> tasks = load_tasks(scene);
  for (const auto& task : tasks) {
    if (task.compositional) continue;
    EXPECT_EQ(stageable_set(scene, tasks, task.id, StagedBy::kExpert),
              stageable_set(scene, tasks, task.id, StagedBy::kPlacement))
        << task.id;
    for (std::uint64_t seed = 0; seed < 40; ++seed) {
      EXPECT_EQ(episode_start(scene, task, tasks, seed, true, StagedBy::kExpert).staged_tasks,
                episode_start(scene, task, tasks, seed, true).staged_tasks)
          << task.id << " seed " << seed;
    }
  }
}

TEST(ExpertOnlyGoals, NoStartSweepsATowelThatAnotherGoalPutsASpoonOn) {
  const Scene scene = load_scene("task_generalization");
  const std::vector<Task> tasks = load_tasks(scene);
  int swept = 0, folds_together = 0;
  for (const auto& task : tasks) {
    if (task.compositional) continue;
    for (std::uint64_t seed = 0; seed < 300; ++seed) {
      const std::vector<std::string> staged =
          episode_start(scene, task, tasks, seed, true, StagedBy::kExpert).staged_tasks;
      const std::set<std::string> ids(staged.begin(), staged.end());
      EXPECT_EQ(ids.size(), staged.size()) << task.id << " seed " << seed;
      EXPECT_LE(staged.size(), static_cast<std::size_t>(scene.staged_starts.max_goals));
      int folds = 0;
      for (const auto& id : staged) folds += id.rfind("fold_cloth_corner_", 0) == 0 ? 1 : 0;
      folds_together += folds >= 2 ? 1 : 0;
      for (const char towel : {'a', 'b'}) {
        const std::string sweep = std::string("sweep_towel_") + towel + "_right";
        if (ids.count(sweep) == 0) continue;
        ++swept;
        for (const char spoon : {'a', 'b'}) {
          EXPECT_EQ(ids.count(std::string("put_spoon_") + spoon + "_on_towel_" + towel), 0u)
              << task.id << " seed " << seed;
        }
      }
    }
  }
  EXPECT_GT(swept, 0);
  EXPECT_GT(folds_together, 0) << "no start folds two corners before a fold";
}

TEST(ExpertOnlyGoals, TheExpertFoldsAStagedCornerAndTheTasksOwnIsStillToDo) {
  const Scene scene = load_scene("task_generalization");
  const std::vector<Task> tasks = load_tasks(scene);
  const Task& task = task_named(tasks, "fold_cloth_corner_4_4");
  std::uint64_t seed = 0;
  auto drawn = [&] {
    return episode_start(scene, task, tasks, seed, true, StagedBy::kExpert).staged_tasks;
  };
  while (drawn() != std::vector<std::string>{"fold_cloth_corner_0_0"}) {
    ASSERT_LT(++seed, 2000u) << "no start stages the first corner's fold alone";
  }
  World world(scene);
  const EpisodeResult e = test::run_expert_staged_start(world, task, seed);
  ASSERT_FALSE(e.error) << *e.error;
  ASSERT_EQ(e.staged_tasks, std::vector<std::string>{"fold_cloth_corner_0_0"})
      << "the expert folded the first corner";
  world.restore_state(e.states.front());
  const StartPositions at_start = start_positions(world);
  std::string why;
  EXPECT_TRUE(goal_holds(task_named(tasks, "fold_cloth_corner_0_0").success, world, at_start, &why))
      << why;
  EXPECT_FALSE(goal_holds(task.success, world, at_start));
}

TEST(ExpertOnlyGoals, AreReadFromTheManifestAndOffByDefault) {
  EXPECT_FALSE(load_scene("semantic_generalization").staged_starts.expert_only_goals);
  EXPECT_TRUE(load_scene("task_generalization").staged_starts.expert_only_goals);
}

TEST(EpisodeStart, ATaskOfAnotherSceneIsRejectedNamingBoth) {
  const Scene drawer = load_scene("drawer");
  const Scene kitchen = load_scene("semantic_generalization");
  const std::vector<Task> tasks = load_tasks(kitchen);
  try {
    episode_start(drawer, tasks.front(), tasks, 0, true);
    FAIL() << "expected InputError";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("semantic_generalization"), std::string::npos);
    EXPECT_NE(std::string(e.what()).find("'drawer'"), std::string::npos) << e.what();
  }
}

// --- the World's side: what it is asked to stage ---

TEST(WorldStaging, AStagedObjectThatIsNotRigidOrAnUnknownTargetIsRejectedNamingIt) {
  World world(load_scene("semantic_generalization"));
  StartConditions start;
  start.staged.push_back({"plate", "bowl", std::nullopt});
  try {
    world.reset(0, start);
    FAIL() << "expected InputError";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("staged object 'plate': not a rigid object"),
              std::string::npos)
        << e.what();
  }
  start.staged = {{"corn", "pot", std::nullopt}};
  try {
    world.reset(0, start);
    FAIL() << "expected InputError";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("unknown target 'pot'"), std::string::npos) << e.what();
  }
}

TEST(WorldStaging, AnObjectPutInTheBowlRestsInItAndTheOthersStayWhereTheyWere) {
  World world(load_scene("semantic_generalization"));
  world.reset(5);
  const StartPositions ordinary = start_positions(world);
  StartConditions start;
  start.staged.push_back({"corn", "bowl", std::nullopt});
  world.reset(5, start);
  Predicate corn_in_bowl;
  corn_in_bowl.type = Predicate::Type::kInside;
  corn_in_bowl.object = "corn";
  corn_in_bowl.target = "bowl";
  std::string why;
  EXPECT_TRUE(goal_holds(corn_in_bowl, world, start_positions(world), &why)) << why;
  for (const auto& [name, position] : ordinary) {
    if (name == "corn") continue;
    EXPECT_LT((object_centre(world, name) - position).norm(), 0.005) << name;
  }
}

TEST(WorldStaging, InTheDependencySceneADrawerOpensAndObjectsGoToTheirCornersAndThePot) {
  // ask for staged starts always, two goals at a time
  Scene scene = load_scene("dependency");
  scene.staged_starts = {1.0, 2};
  const std::vector<Task> tasks = load_tasks(scene);
  const Task& task = task_named(tasks, "put_corn_on_plate");
  World world(scene);
  std::set<std::string> seen;
  for (std::uint64_t seed = 0; seed < 12; ++seed) {
    const EpisodeStart start = episode_start(scene, task, tasks, seed, true);
    ASSERT_FALSE(start.staged_tasks.empty()) << "seed " << seed;
    world.reset(seed, start.conditions);
    const StartPositions at_start = start_positions(world);
    for (const auto& id : start.staged_tasks) {
      std::string why;
      EXPECT_TRUE(goal_holds(task_named(tasks, id).success, world, at_start, &why))
          << "seed " << seed << ": staged " << id << ": " << why;
      seen.insert(id);
    }
    EXPECT_FALSE(goal_holds(task.success, world, at_start)) << "seed " << seed;
  }
  EXPECT_EQ(seen.size(), 4u);
}

TEST(WorldStaging, ASpotOverlappingAWallSidewaysIsDrawnAgainRatherThanLiftedForever) {
  // seed 2000246 of the dependency scene's open_drawer first drew the corn, staged on the plate
  // beside the cabinet, a spot that overlaps the cabinet's side: no lift could clear it
  const Scene scene = load_scene("dependency");
  const std::vector<Task> tasks = load_tasks(scene);
  const Task& task = task_named(tasks, "open_drawer");
  const std::uint64_t seed = 2000246;
  const EpisodeStart start = episode_start(scene, task, tasks, seed, true);
  ASSERT_NE(std::find(start.staged_tasks.begin(), start.staged_tasks.end(), "put_corn_on_plate"),
            start.staged_tasks.end());
  World world(scene);
  ASSERT_NO_THROW(world.reset(seed, start.conditions));
  const StartPositions at_start = start_positions(world);
  for (const auto& id : start.staged_tasks) {
    std::string why;
    EXPECT_TRUE(goal_holds(task_named(tasks, id).success, world, at_start, &why))
        << id << ": " << why;
  }
  const mjModel* m = world.model();
  const mjData* d = world.data();
  const int corn = mj_name2id(m, mjOBJ_BODY, "corn");
  for (int i = 0; i < d->ncon; ++i) {
    const mjContact& c = d->contact[i];
    if (m->geom_bodyid[c.geom1] != corn && m->geom_bodyid[c.geom2] != corn) continue;
    EXPECT_GT(c.dist, -1e-3) << mj_id2name(m, mjOBJ_GEOM, c.geom1) << " - "
                             << mj_id2name(m, mjOBJ_GEOM, c.geom2);
  }
}

// --- the manifest option ---

class StagedManifest : public ::testing::Test {
 protected:
  std::filesystem::path dir_ = [] {
    auto d = std::filesystem::temp_directory_path() / ("tra_staged_" + std::to_string(::getpid()));
    std::filesystem::create_directories(d);
    return d;
  }();
  std::string error_loading(const std::string& staged_starts) {
    const auto path = dir_ / "staged.json";
    std::ofstream(path) << R"({"name": "staged", "mjcf": ")"
                        << (scenes_dir() / "empty.xml").string() << R"(", "staged_starts": )"
                        << staged_starts << R"(, "objects": []})";
    try {
      load_scene(path.string());
    } catch (const InputError& e) {
      return e.what();
    }
    return "";
  }
  void TearDown() override { std::filesystem::remove_all(dir_); }
};

TEST_F(StagedManifest, IsReadWithItsDefaults) {
  EXPECT_EQ(error_loading(R"({"probability": 0.25})"), "");
  const Scene scene = load_scene((dir_ / "staged.json").string());
  EXPECT_EQ(scene.staged_starts.probability, 0.25);
  EXPECT_EQ(scene.staged_starts.max_goals, 1);
  EXPECT_EQ(load_scene("empty").staged_starts.probability, 0.0);
}

TEST_F(StagedManifest, BadEntriesAreNamed) {
  std::string e = error_loading(R"({"probability": 1.5})");
  EXPECT_NE(e.find("staged_starts: 'probability' must be in [0, 1]"), std::string::npos) << e;
  e = error_loading(R"({"probability": 0.5, "max_goals": 0})");
  EXPECT_NE(e.find("'max_goals' must be at least 1"), std::string::npos) << e;
  e = error_loading(R"({"probability": 0.5, "maximum": 2})");
  EXPECT_NE(e.find("unknown key 'maximum'"), std::string::npos) << e;
  e = error_loading(R"({"max_goals": 2})");
  EXPECT_NE(e.find("missing key 'probability'"), std::string::npos) << e;
  e = error_loading(R"({"probability": 0.5, "expert_only_goals": "yes"})");
  EXPECT_NE(e.find("expert_only_goals"), std::string::npos) << e;
  e = error_loading("0.5");
  EXPECT_NE(e.find("staged_starts: expected an object"), std::string::npos) << e;
}

}  // namespace
}  // namespace tra::sim
