// Episodes that `station demos` writes are complete episode files that replay bit for bit through
// the sim library.

#include <unistd.h>

#include <filesystem>
#include <string>

#include <gtest/gtest.h>

#include "base/station_process.h"
#include "sim/episodes/episode_file.h"
#include "sim/tasks/task.h"

namespace tra {
namespace {

TEST(DemoReplay, EpisodesWrittenByTheStationReplayExactly) {
  const auto dir = std::filesystem::temp_directory_path() / ("tra_demos_" + std::to_string(::getpid()));
  std::filesystem::remove_all(dir);
  const auto [status, output] = station::run_command(
      std::string(STATION_BINARY) + " demos --scene semantic_generalization --task put_corn_in_bowl"
      " --episodes 2 --seed-start 7 --out " + dir.string());
  ASSERT_EQ(status, 0) << output;

  const sim::Scene scene = sim::load_scene("semantic_generalization");
  const sim::Task task = sim::find_task(scene, "put_corn_in_bowl");
  sim::World world(scene);
  int replayed = 0;
  for (const auto& entry : std::filesystem::directory_iterator(dir)) {
    if (entry.path().extension() != ".h5") continue;
    const sim::EpisodeRecord e = sim::read_episode_file(entry.path());
    const sim::EpisodeSummary& s = e.summary;
    EXPECT_EQ(entry.path().stem(), s.id);
    EXPECT_TRUE(s.progress.success) << entry.path();
    EXPECT_EQ(s.kind, "demo");
    EXPECT_EQ(s.driver, "expert");
    EXPECT_EQ(s.cameras, (std::vector<std::string>{"over_shoulder", "wrist"}));
    for (const auto& [camera, frames] : e.frames) {
      ASSERT_EQ(frames.size(), e.states.size()) << camera;
      EXPECT_EQ(frames.back().width, 128);
      EXPECT_EQ(frames.back().height, 128);
    }
    // the task holds in the final state, by the recorded sub-goals too
    for (const auto met : e.sub_goals_met.back()) EXPECT_EQ(met, 1);

    world.reset(s.seed, task.start);
    ASSERT_EQ(world.save_state(), e.states.front()) << entry.path();
    for (std::size_t i = 0; i < e.actions.size(); ++i) {
      world.step(e.actions[i]);
      ASSERT_EQ(world.save_state(), e.states[i + 1]) << entry.path() << " step " << i;
      ASSERT_EQ(world.proprio(), e.proprio[i + 1]) << entry.path() << " step " << i;
    }
    ++replayed;
  }
  EXPECT_EQ(replayed, 2);
  std::filesystem::remove_all(dir);
}

}  // namespace
}  // namespace tra
