#include "sim/episodes/episode.h"

#include <gtest/gtest.h>

#include "sim/base/error.h"
#include "sim/tasks/expert.h"
#include "sim/tasks/staged_start.h"

#include "staged_by_expert.h"

namespace tra::sim {
namespace {

// holds the arm where it is, gripper open
class StillDriver final : public Driver {
 public:
  Action act(const World&) override { return {0, 0, 0, 0, 0, 0, 1}; }
  std::string name() const override { return "still"; }
};

class EpisodeTest : public ::testing::Test {
 protected:
  Scene scene_ = load_scene("drawer");
  Task task_ = find_task(scene_, "open_drawer");
  World world_{scene_};

  EpisodeResult expert_episode(std::uint64_t seed) {
    return run_expert_episode(world_, task_, seed);
  }
};

TEST_F(EpisodeTest, RecordsOneStateMoreThanActions) {
  const EpisodeResult e = expert_episode(2);
  EXPECT_TRUE(e.progress.success);
  EXPECT_GT(e.steps, 5);
  EXPECT_EQ(e.actions.size(), static_cast<std::size_t>(e.steps));
  EXPECT_EQ(e.proprio.size(), e.actions.size());
  EXPECT_EQ(e.states.size(), e.actions.size() + 1);
  EXPECT_EQ(e.driver, "expert");
  EXPECT_EQ(e.instruction, "open the drawer");
}

TEST_F(EpisodeTest, ReplayingRecordedActionsReproducesEveryState) {
  const EpisodeResult e = expert_episode(3);
  world_.reset(e.seed, task_.start);
  ASSERT_EQ(world_.save_state(), e.states[0]);
  for (std::size_t i = 0; i < e.actions.size(); ++i) {
    world_.step(e.actions[i]);
    ASSERT_EQ(world_.save_state(), e.states[i + 1]) << "step " << i;
  }
}

TEST_F(EpisodeTest, ADivergingSimulationEndsTheEpisodeWithItsErrorAndKeepsWhatWasRecorded) {
  // a driver that corrupts the state on its third action, as a NaN from a bad model would
  class Saboteur final : public Driver {
   public:
    Action act(const World& world) override {
      if (world.step_index() == 2) {
        WorldState s = world.save_state();
        s.values[7] = std::nan("");
        const_cast<World&>(world).restore_state(s);
      }
      return {0.01, 0, 0, 0, 0, 0, 1};
    }
    std::string name() const override { return "saboteur"; }
  } saboteur;
  const EpisodeResult e = run_episode(world_, task_, saboteur, 1);
  ASSERT_TRUE(e.error.has_value());
  EXPECT_NE(e.error->find("step 2"), std::string::npos) << *e.error;
  EXPECT_EQ(e.actions.size(), 2u);
  EXPECT_EQ(e.states.size(), 3u);
  // the world recovers with a reset
  const EpisodeResult next = expert_episode(1);
  EXPECT_TRUE(next.progress.success);
}

// The expert does food_on_plate's first stage (the sushi onto the plate) and only then does the
// other driver act, from a state where that stage is done, until the episode ends.
TEST(HandoverTest, TheDriverTakesOverOnceTheExpertsStagesAreDone) {
  const Scene scene = load_scene("semantic_generalization");
  const Task task = find_task(scene, "food_on_plate");
  const Task first_stage = find_task(scene, "put_sushi_on_plate");
  World world(scene);
  class Still final : public Driver {
   public:
    explicit Still(const Task& stage) : stage_(stage) {}
    Action act(const World& w) override {
      if (!first_step_) {
        first_step_ = w.step_index();
        TaskMonitor monitor(stage_, w);
        stage_done_ = monitor.update(w).partial == 1.0;
      }
      ++steps_;
      return {0, 0, 0, 0, 0, 0, 1};
    }
    std::string name() const override { return "still"; }
    const Task& stage_;
    std::optional<int> first_step_;
    bool stage_done_ = false;
    int steps_ = 0;
  } still(first_stage);
  HandoverDriver handover(task, 1, still);
  EXPECT_EQ(handover.name(), "still");
  EpisodeOptions options;
  options.step_limit = 80;
  const EpisodeResult e = run_episode(world, task, handover, 4, options);
  ASSERT_FALSE(e.error) << *e.error;
  EXPECT_TRUE(handover.handed_over());
  ASSERT_TRUE(still.first_step_) << "the driver never acted";
  EXPECT_GT(*still.first_step_, 10) << "the expert's pick and place takes more steps than that";
  EXPECT_TRUE(still.stage_done_) << "the sushi is not on the plate when the driver takes over";
  EXPECT_EQ(still.steps_, 80 - *still.first_step_) << "the driver acts on every step after";
  EXPECT_EQ(e.driver, "still");
  EXPECT_EQ(e.progress.partial, 0.5) << "the corn is the driver's, and it stood still";

  // no stage left to the driver, and the expert alone with no stages, are refused
  try {
    HandoverDriver none_left(task, 2, still);
    FAIL() << "2 of food_on_plate's 2 stages were accepted";
  } catch (const InputError& error) {
    EXPECT_NE(std::string(error.what()).find("task 'food_on_plate' has 2, so none would be left to still"),
              std::string::npos)
        << error.what();
  }
  HandoverDriver at_once(task, 0, still);
  EXPECT_TRUE(at_once.handed_over());
}

// A staged start set up by the expert: put_corn_on_plate begins where a demonstration of
// put_sushi_on_plate ends, the sushi where the expert puts it and the arm over it, with the
// steps counted from 0 and the recorded start enough to replay the episode.
TEST(StagedByExpertTest, TheEpisodeStartsWhereTheStagedTasksDemonstrationEnds) {
  const Scene scene = load_scene("semantic_generalization");
  const Task task = find_task(scene, "put_corn_on_plate");
  const std::vector<Task> tasks = load_tasks(scene);
  std::uint64_t seed = 0;
  while (true) {
    const auto staged = episode_start(scene, task, tasks, seed, true).staged_tasks;
    if (staged == std::vector<std::string>{"put_sushi_on_plate"}) break;
    ASSERT_LT(++seed, 200u) << "no start in 200 seeds stages the sushi alone";
  }
  StillDriver still;
  World world(scene);
  EpisodeOptions options;
  options.staged_start = true;
  options.staged_by_expert = true;
  options.arm_start_probability = 1.0;  // does not apply: the expert leaves the arm
  options.step_limit = 5;
  const EpisodeResult e = run_episode(world, task, still, seed, options);
  ASSERT_FALSE(e.error) << *e.error;
  EXPECT_EQ(e.staged_tasks, std::vector<std::string>{"put_sushi_on_plate"});
  EXPECT_EQ(e.steps, 5) << "the expert's steps are not the episode's";
  EXPECT_FALSE(e.arm_started_away);

  world.reset(seed);
  world.restore_state(e.states.front());
  const Eigen::Vector3d sushi = world.object_pose("sushi").position_m;
  const Eigen::Vector3d plate = world.object_pose("plate").position_m;
  EXPECT_LT((sushi - plate).head<2>().norm(), 0.01) << "the expert puts the first item in the middle";
  EXPECT_LT((world.ee_position() - sushi).head<2>().norm(), 0.03) << "the arm retreats over it";
  EXPECT_GT(world.ee_position().z() - sushi.z(), 0.05);
  for (std::size_t i = 0; i < e.actions.size(); ++i) {
    world.step(e.actions[i]);
    ASSERT_EQ(world.save_state(), e.states[i + 1]) << "step " << i;
  }
}

// A placement seed draws where the expert puts the corn on the plate: spots that differ from seed
// to seed, each a success, the same spot again for the same seed; without one it is the middle.
TEST(ExpertPlacementSeed, DrawsAClearSpotPerSeedAndWithoutOnePutsItInTheMiddle) {
  const Scene scene = load_scene("semantic_generalization");
  const Task task = find_task(scene, "put_corn_on_plate");
  World world(scene);
  auto corn_from_plate = [&](std::optional<std::uint64_t> placement) {
    ScriptedExpert expert(task.expert, placement);
    EpisodeOptions options;
    options.stop_on_success = false;
    const EpisodeResult e = run_episode(world, task, expert, /*seed=*/7, options);
    EXPECT_TRUE(e.progress.success) << (placement ? *placement : 0);
    return Eigen::Vector2d(
        (world.object_pose("corn").position_m - world.object_pose("plate").position_m).head<2>());
  };
  EXPECT_LT(corn_from_plate(std::nullopt).norm(), 0.01);
  std::vector<Eigen::Vector2d> drawn;
  for (std::uint64_t placement = 0; placement < 6; ++placement) {
    drawn.push_back(corn_from_plate(placement));
  }
  EXPECT_LT((corn_from_plate(3) - drawn[3]).norm(), 1e-9) << "the same seed, the same spot";
  int away_from_middle = 0, distinct = 0;
  for (std::size_t i = 0; i < drawn.size(); ++i) {
    away_from_middle += drawn[i].norm() > 0.02 ? 1 : 0;
    bool seen = false;
    for (std::size_t j = 0; j < i; ++j) seen = seen || (drawn[i] - drawn[j]).norm() < 0.01;
    distinct += seen ? 0 : 1;
  }
  EXPECT_GE(away_from_middle, 3);
  EXPECT_GE(distinct, 3);
}

// With random placement the expert that stages the sushi puts it where the seed says, and the
// episode records nothing of it but its start
TEST(StagedByExpertTest, RandomPlacementMovesWhereTheStagedObjectLies) {
  const Scene scene = load_scene("semantic_generalization");
  const Task task = find_task(scene, "put_corn_on_plate");
  const std::vector<Task> tasks = load_tasks(scene);
  StillDriver still;
  World world(scene);
  int moved = 0, staged = 0;
  for (std::uint64_t seed = 0; seed < 300 && staged < 4; ++seed) {
    if (episode_start(scene, task, tasks, seed, true).staged_tasks !=
        std::vector<std::string>{"put_sushi_on_plate"}) {
      continue;
    }
    ++staged;
    EpisodeOptions options;
    options.staged_by_expert = true;
    options.step_limit = 1;
    auto sushi_from_plate = [&](bool random) {
      options.random_placement = random;
      const EpisodeResult e = run_episode(world, task, still, seed, options);
      EXPECT_EQ(e.staged_tasks, std::vector<std::string>{"put_sushi_on_plate"}) << seed;
      world.restore_state(e.states.front());
      return Eigen::Vector2d(
          (world.object_pose("sushi").position_m - world.object_pose("plate").position_m).head<2>());
    };
    EXPECT_LT(sushi_from_plate(false).norm(), 0.01) << "seed " << seed;
    moved += sushi_from_plate(true).norm() > 0.02 ? 1 : 0;
  }
  ASSERT_EQ(staged, 4) << "too few starts stage the sushi alone";
  EXPECT_GE(moved, 2);
}

// In the dependency scene the expert takes the mushroom out of a drawer that the staged task's
// own start opens; a goal whose start opens the drawer the task itself opens is not staged.
TEST(StagedByExpertTest, AStagedTasksOpenDrawerIsOpenedForItAndNotForTheDrawersOwnTask) {
  const Scene scene = load_scene("dependency");
  const std::vector<Task> tasks = load_tasks(scene);
  const Task corn = find_task(scene, "put_corn_on_plate");
  std::uint64_t seed = 0;
  while (episode_start(scene, corn, tasks, seed, true).staged_tasks !=
         std::vector<std::string>{"take_mushroom_out_of_drawer"}) {
    ASSERT_LT(++seed, 400u) << "no start in 400 seeds stages the mushroom alone";
  }
  const EpisodeStart drawn = episode_start(scene, corn, tasks, seed, true);
  const EpisodeStart start = expert_staging_start(scene, corn, tasks, drawn);
  EXPECT_EQ(start.staged_tasks, drawn.staged_tasks);
  EXPECT_TRUE(start.conditions.staged.empty()) << "the expert moves the mushroom, not the start";
  EXPECT_EQ(start.conditions.joints.at("drawer_slide"), 0.1);

  World world(scene);
  const EpisodeResult e = test::run_expert_staged_start(world, corn, seed);
  ASSERT_FALSE(e.error) << *e.error;
  EXPECT_EQ(e.staged_tasks, drawn.staged_tasks) << "the expert took the mushroom out";

  // the drawer's own task: take_mushroom_out_of_drawer's start opens the drawer open_drawer opens
  const Task open = find_task(scene, "open_drawer");
  EpisodeStart mushroom_out{open.start, {"take_mushroom_out_of_drawer"}};
  const EpisodeStart dropped = expert_staging_start(scene, open, tasks, mushroom_out);
  EXPECT_TRUE(dropped.staged_tasks.empty());
  EXPECT_TRUE(dropped.conditions.joints.empty());
  EpisodeStart unknown{open.start, {"fly_to_the_moon"}};
  EXPECT_THROW(expert_staging_start(scene, open, tasks, unknown), InputError);
}

}  // namespace
}  // namespace tra::sim
