#include "sim/episode.h"

#include <fstream>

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
  std::filesystem::path dir_ = [] {
    auto d = std::filesystem::temp_directory_path() / ("tra_episode_" + std::to_string(::getpid()));
    std::filesystem::create_directories(d);
    return d;
  }();
  void TearDown() override { std::filesystem::remove_all(dir_); }

  EpisodeResult expert_episode(std::uint64_t seed) {
    ScriptedExpert expert(task_.expert);
    EpisodeOptions options;
    options.stop_on_success = false;
    return run_episode(world_, task_, expert, seed, options);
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

TEST_F(EpisodeTest, JsonRoundTripKeepsEveryValueExactly) {
  const EpisodeResult e = expert_episode(4);
  const auto path = dir_ / "episode.json";
  write_episode_json(e, path);
  EXPECT_FALSE(std::filesystem::exists(dir_ / "episode.json.tmp"));
  const EpisodeResult back = read_episode_json(path);
  EXPECT_EQ(back.seed, e.seed);
  EXPECT_EQ(back.steps, e.steps);
  EXPECT_EQ(back.progress.success, e.progress.success);
  EXPECT_EQ(back.actions, e.actions);
  EXPECT_EQ(back.proprio, e.proprio);
  EXPECT_EQ(back.states, e.states);
}

TEST_F(EpisodeTest, TruncatedOrInconsistentFilesAreRejectedNamingTheFile) {
  const EpisodeResult e = expert_episode(5);
  const auto path = dir_ / "episode.json";
  write_episode_json(e, path);
  std::string text;
  {
    std::ifstream in(path);
    text.assign(std::istreambuf_iterator<char>(in), {});
  }
  std::ofstream(dir_ / "cut.json") << text.substr(0, text.size() / 2);
  try {
    read_episode_json(dir_ / "cut.json");
    FAIL();
  } catch (const InputError& err) {
    EXPECT_NE(std::string(err.what()).find("cut.json"), std::string::npos) << err.what();
  }
  EpisodeResult broken = e;
  broken.states.pop_back();
  write_episode_json(broken, dir_ / "short.json");
  try {
    read_episode_json(dir_ / "short.json");
    FAIL();
  } catch (const InputError& err) {
    EXPECT_NE(std::string(err.what()).find("do not match"), std::string::npos) << err.what();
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
