// Episodes that `station demos` writes replay bit for bit through the sim library.

#include <cstdlib>
#include <filesystem>

#include <gtest/gtest.h>

#include "sim/episode.h"
#include "sim/task.h"

namespace tra {
namespace {

TEST(DemoReplay, EpisodesWrittenByTheStationReplayExactly) {
  const auto dir = std::filesystem::temp_directory_path() / ("tra_demos_" + std::to_string(::getpid()));
  std::filesystem::remove_all(dir);
  const std::string command = std::string(STATION_BINARY) +
                              " demos --scene semantic_generalization --task put_corn_in_bowl"
                              " --episodes 2 --seed-start 7 --out " + dir.string() + " > /dev/null";
  ASSERT_EQ(std::system(command.c_str()), 0) << command;

  const sim::Scene scene = sim::load_scene("semantic_generalization");
  const sim::Task task = sim::find_task(scene, "put_corn_in_bowl");
  sim::World world(scene);
  int replayed = 0;
  for (const auto& entry : std::filesystem::directory_iterator(dir)) {
    const sim::EpisodeResult e = sim::read_episode_json(entry.path());
    EXPECT_TRUE(e.progress.success) << entry.path();
    world.reset(e.seed, task.start);
    ASSERT_EQ(world.save_state(), e.states.front()) << entry.path();
    for (std::size_t i = 0; i < e.actions.size(); ++i) {
      world.step(e.actions[i]);
      ASSERT_EQ(world.save_state(), e.states[i + 1]) << entry.path() << " step " << i;
    }
    ++replayed;
  }
  EXPECT_EQ(replayed, 2);
  std::filesystem::remove_all(dir);
}

}  // namespace
}  // namespace tra
