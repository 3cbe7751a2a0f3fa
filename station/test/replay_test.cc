#include "store/replay.h"

#include <gtest/gtest.h>

#include "sim/base/error.h"
#include "sim/episodes/episode.h"
#include "sim/tasks/expert.h"

namespace tra::station {
namespace {

// an expert episode of the drawer scene as a record, without frames
sim::EpisodeRecord drawer_episode(sim::Physics physics = sim::Physics::kMuJoCo) {
  const sim::Scene scene = sim::load_scene("drawer");
  const sim::Task task = sim::find_task(scene, "close_drawer");
  sim::WorldOptions options;
  options.physics = physics;
  sim::World world(scene, options);
  sim::EpisodeResult e = sim::run_expert_episode(world, task, 4);
  sim::EpisodeRecord r;
  r.summary.id = "replayed";
  r.summary.scene = "drawer";
  r.summary.seed = 4;
  r.summary.steps = e.steps;
  r.summary.progress = e.progress;
  r.summary.control_hz = world.options().control_hz;
  r.summary.physics = sim::to_string(physics);
  r.states = std::move(e.states);
  r.actions = std::move(e.actions);
  r.proprio = e.proprio;
  r.proprio.push_back(world.proprio());
  r.step_wall_s.assign(r.actions.size(), 0.0);
  r.sub_goals_met.assign(r.states.size(), std::vector<std::uint8_t>(e.progress.sub_goals.size()));
  return r;
}

class ReplayTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() { recorded_ = new sim::EpisodeRecord(drawer_episode()); }
  static void TearDownTestSuite() { delete recorded_; }
  static sim::EpisodeRecord* recorded_;
};
sim::EpisodeRecord* ReplayTest::recorded_ = nullptr;

TEST_F(ReplayTest, ARecordedEpisodeReplaysBitForBit) {
  const ReplayReport report = replay_episode(*recorded_);
  EXPECT_TRUE(report.matches());
  EXPECT_GT(report.steps, 5);
  EXPECT_EQ(report.steps, recorded_->summary.steps);
  EXPECT_EQ(report.states_compared, report.steps + 1);
}

TEST_F(ReplayTest, AnEpisodeRecordedUnderBulletReplaysBitForBitUnderBulletAndNotUnderMuJoCo) {
  sim::EpisodeRecord r = drawer_episode(sim::Physics::kBullet);
  const ReplayReport report = replay_episode(r);
  EXPECT_TRUE(report.matches()) << "first mismatch at state " << report.first_mismatch.value_or(-1);
  EXPECT_EQ(report.states_compared, r.summary.steps + 1);
  r.summary.physics = "mujoco";  // as if the file did not say: the other engine moves otherwise
  EXPECT_FALSE(replay_episode(r).matches());
}

TEST_F(ReplayTest, AnEpisodeThatStartsAwayFromAResetReplaysFromItsRecordedStart) {
  // as a teleop episode started after the arm was moved: only restore_state reaches its start
  constexpr std::size_t kSkipped = 5;
  sim::EpisodeRecord r = *recorded_;
  r.states.erase(r.states.begin(), r.states.begin() + kSkipped);
  r.actions.erase(r.actions.begin(), r.actions.begin() + kSkipped);
  r.proprio.erase(r.proprio.begin(), r.proprio.begin() + kSkipped);
  r.step_wall_s.erase(r.step_wall_s.begin(), r.step_wall_s.begin() + kSkipped);
  r.sub_goals_met.erase(r.sub_goals_met.begin(), r.sub_goals_met.begin() + kSkipped);
  r.summary.steps -= static_cast<int>(kSkipped);
  const ReplayReport report = replay_episode(r);
  EXPECT_TRUE(report.matches()) << "first mismatch at state " << report.first_mismatch.value_or(-1);
  EXPECT_EQ(report.states_compared, r.summary.steps + 1);
}

TEST_F(ReplayTest, AChangedActionIsFoundAtTheStateAfterIt) {
  sim::EpisodeRecord r = *recorded_;
  r.actions[3][0] += 1e-12;  // far below anything a float32 or decimal round trip would keep
  const ReplayReport report = replay_episode(r);
  EXPECT_FALSE(report.matches());
  ASSERT_TRUE(report.first_mismatch.has_value());
  EXPECT_EQ(*report.first_mismatch, 4);
  EXPECT_EQ(report.steps, 4);
  EXPECT_GT(report.values_differing, 0);
  EXPECT_GT(report.largest_difference, 0.0);
  EXPECT_LT(report.largest_difference, 1e-6);
}

TEST_F(ReplayTest, AChangedStateNamesTheValueWithTheLargestDifference) {
  sim::EpisodeRecord r = *recorded_;
  r.states[2].values[9] += 0.5;
  r.states[2].values[10] += 0.25;
  const ReplayReport report = replay_episode(r);
  ASSERT_TRUE(report.first_mismatch.has_value());
  EXPECT_EQ(*report.first_mismatch, 2);
  EXPECT_EQ(report.values_differing, 2);
  EXPECT_EQ(report.largest_difference_index, 9);
  EXPECT_NEAR(report.largest_difference, 0.5, 1e-9);
}

TEST_F(ReplayTest, AStateOfAnotherModelIsAnInputError) {
  sim::EpisodeRecord r = *recorded_;
  r.summary.scene = "semantic_generalization";
  EXPECT_THROW(replay_episode(r), sim::InputError);
}

}  // namespace
}  // namespace tra::station
