// Arm starts (draw_arm_start, StartConditions::arm_position): the arm begins an episode over the
// table, as the end of another task's demonstration leaves it, instead of at home; where it
// cannot go there, it starts at home after all. The objects start where they would anyway.

#include <gtest/gtest.h>

#include <map>

#include "sim/base/error.h"
#include "sim/episodes/episode.h"
#include "sim/tasks/expert.h"
#include "sim/tasks/staged_start.h"

namespace tra::sim {
namespace {

bool inside(const Range& r, double v) { return v >= r.lo && v <= r.hi; }

TEST(DrawArmStart, ComesWithItsProbabilityInsideTheRegionAndTheSameForTheSameSeed) {
  const ArmStartRegion region;
  int drawn = 0;
  for (std::uint64_t seed = 0; seed < 1000; ++seed) {
    EXPECT_FALSE(draw_arm_start(seed, 0.0)) << seed;
    const auto always = draw_arm_start(seed, 1.0);
    ASSERT_TRUE(always) << seed;
    EXPECT_TRUE(inside(region.x, always->x()) && inside(region.y, always->y()) &&
                inside(region.z, always->z()))
        << seed << ": " << always->transpose();
    const auto half = draw_arm_start(seed, 0.5);
    drawn += half ? 1 : 0;
    if (half) {
      EXPECT_EQ(*half, *always) << "the point does not depend on the probability";
    }
    EXPECT_EQ(draw_arm_start(seed, 0.5).has_value(), half.has_value());
  }
  EXPECT_GT(drawn, 440);
  EXPECT_LT(drawn, 560);
  EXPECT_THROW(draw_arm_start(0, 1.5), InputError);
  EXPECT_THROW(draw_arm_start(0, -0.1), InputError);
}

class ArmStart : public ::testing::Test {
 protected:
  Scene scene_ = load_scene("semantic_generalization");
  Task task_ = find_task(scene_, "put_sushi_on_plate");
  World world_{scene_};
};

TEST_F(ArmStart, TheEndEffectorStartsWhereItIsDrawnAndTheObjectsWhereTheyWouldHaveBeen) {
  world_.reset(0, task_.start);
  const Eigen::Vector3d home = world_.ee_position();
  int away = 0;
  for (std::uint64_t seed = 0; seed < 20; ++seed) {
    world_.reset(seed, task_.start);
    std::map<std::string, Eigen::Vector3d> at_home;
    for (const SceneObject& o : scene_.objects) at_home[o.name] = world_.object_pose(o.name).position_m;

    StartConditions start = task_.start;
    start.arm_position = draw_arm_start(seed, 1.0);
    world_.reset(seed, start);
    if (world_.arm_started_away()) {
      ++away;
      EXPECT_LT((world_.ee_position() - *start.arm_position).norm(), 0.01)
          << "seed " << seed << ": drawn " << start.arm_position->transpose() << ", at "
          << world_.ee_position().transpose();
    } else {
      EXPECT_LT((world_.ee_position() - home).norm(), 1e-3) << "seed " << seed;
    }
    for (const SceneObject& o : scene_.objects) {
      EXPECT_LT((world_.object_pose(o.name).position_m - at_home[o.name]).norm(), 2e-3)
          << "seed " << seed << ": " << o.name;
    }
  }
  EXPECT_GE(away, 14) << "most draws over this table are free";
}

TEST_F(ArmStart, WhereTheArmWouldTouchSomethingItStartsAtHome) {
  world_.reset(3, task_.start);
  const Eigen::Vector3d home = world_.ee_position();
  const Eigen::Vector3d plate = world_.object_pose("plate").position_m;
  StartConditions start = task_.start;
  start.arm_position = Eigen::Vector3d(plate.x(), plate.y(), plate.z() - 0.02);  // into it
  world_.reset(3, start);
  EXPECT_FALSE(world_.arm_started_away());
  EXPECT_LT((world_.ee_position() - home).norm(), 1e-3);
  start.arm_position = Eigen::Vector3d(1.5, 0.0, 0.0);  // out of reach
  world_.reset(3, start);
  EXPECT_FALSE(world_.arm_started_away());
}

TEST_F(ArmStart, AnEpisodeStartsFromItsArmStartAndTheExpertStillCompletesTheTasks) {
  EpisodeOptions options;
  options.arm_start_probability = 1.0;
  options.stop_on_success = false;
  int away = 0, successes = 0, episodes = 0;
  for (const Task& task : load_tasks(scene_)) {
    if (task.compositional) continue;
    for (std::uint64_t seed : {11u, 12u}) {
      const EpisodeStart start = start_of_episode(scene_, task, seed, options);
      world_.reset(seed, start.conditions);
      const WorldState first = world_.save_state();
      ScriptedExpert expert(task.expert);
      const EpisodeResult e = run_episode(world_, task, expert, seed, options);
      EXPECT_EQ(e.states.front(), first) << task.id << " seed " << seed;
      away += e.arm_started_away ? 1 : 0;
      successes += e.progress.success ? 1 : 0;
      ++episodes;
    }
  }
  EXPECT_GE(away, episodes * 3 / 4);
  EXPECT_GE(successes, episodes - 2) << "the expert plans from wherever the arm is";
}

}  // namespace
}  // namespace tra::sim
