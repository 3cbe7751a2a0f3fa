#include "sim/episode.h"

#include <gtest/gtest.h>

#include "sim/error.h"
#include "sim/expert.h"

namespace tra::sim {
namespace {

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

}  // namespace
}  // namespace tra::sim
