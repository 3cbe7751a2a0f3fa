#include <unistd.h>

#include <gtest/gtest.h>

#include <cstdio>
#include <fstream>
#include <sstream>

#include "base/station_process.h"
#include "sim/base/error.h"
#include "sim/episodes/episode.h"
#include "sim/tasks/expert.h"
#include "sim/tasks/task.h"
#include "store/index.h"
#include "store/rescore.h"

namespace tra::station {
namespace {

namespace fs = std::filesystem;

// a live expert episode recorded by the station before the predicates carried a version: the
// session stopped on success while the mushroom was still held over the open drawer
constexpr const char* kOldEpisode = "20261215T213953678-drawer-put_mushroom_in_drawer-s2";

std::string slurp(const fs::path& path) {
  std::ifstream in(path, std::ios::binary);
  return {std::istreambuf_iterator<char>(in), {}};
}

// runs the station binary; returns its exit status and fills `output` with stdout and stderr
int run_station(const std::string& arguments, std::string* output) {
  auto [status, printed] = run_command(std::string(STATION_BINARY) + " " + arguments);
  *output += printed;
  return status;
}

class RescoreTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() / ("tra_rescore_" + std::to_string(::getpid()) + "_" +
                                        ::testing::UnitTest::GetInstance()->current_test_info()->name());
    fs::remove_all(dir_);
    fs::create_directories(dir_);
    fs::copy_file(fs::path(TRA_TEST_DATA) / (std::string(kOldEpisode) + ".h5"),
                  dir_ / (std::string(kOldEpisode) + ".h5"));
  }
  void TearDown() override { fs::remove_all(dir_); }
  fs::path dir_;
};

TEST_F(RescoreTest, AnOldRecordingIsRescoredBesideItsRecordedScore) {
  const fs::path file = dir_ / (std::string(kOldEpisode) + ".h5");
  const std::string before = slurp(file);
  const sim::EpisodeSummary recorded = sim::read_episode_summary(file);
  ASSERT_EQ(recorded.predicate_version, 1);  // no version attribute: the first predicates
  ASSERT_TRUE(recorded.progress.success);

  std::string output;
  EXPECT_EQ(run_station("rescore --recordings " + dir_.string(), &output), 0) << output;
  const std::string today = std::to_string(sim::kPredicateVersion);
  EXPECT_NE(output.find(std::string(kOldEpisode) + "  v1 success 1.00 -> v" + today +
                        " fail 0.00  (changed)"),
            std::string::npos)
      << output;
  EXPECT_NE(
      output.find("1 rescored with predicate version " + today + ", 1 changed success, 0 failed"),
      std::string::npos)
      << output;

  EXPECT_EQ(slurp(file), before) << "the episode file keeps the score it was recorded with";
  const auto rescore = read_rescore(dir_, kOldEpisode);
  ASSERT_TRUE(rescore);
  EXPECT_EQ(rescore->predicate_version, sim::kPredicateVersion);
  EXPECT_FALSE(rescore->progress.success);
  ASSERT_EQ(rescore->progress.sub_goals.size(), 1u);
  EXPECT_EQ(rescore->progress.sub_goals[0].why_not, "mushroom is held by the gripper");

  // the index shows the new score and the recorded one, and keeps them through a rebuild
  EpisodeIndex index(dir_);
  for (int pass = 0; pass < 2; ++pass) {
    const auto row = index.find(kOldEpisode);
    ASSERT_TRUE(row);
    EXPECT_EQ(row->summary.predicate_version, sim::kPredicateVersion);
    EXPECT_FALSE(row->summary.progress.success);
    ASSERT_TRUE(row->summary.recorded_score);
    EXPECT_EQ(row->summary.recorded_score->predicate_version, 1);
    EXPECT_TRUE(row->summary.recorded_score->progress.success);
    EpisodeFilter successes;
    successes.success = true;
    EXPECT_TRUE(index.list(successes).empty());
    index.rebuild();
  }
}

TEST_F(RescoreTest, AMalformedRescoreFileIsReportedAndTheRecordedScoreStands) {
  std::ofstream(rescore_path(dir_, kOldEpisode)) << "{\"predicate_version\": ";
  EpisodeIndex index(dir_);
  const ReconcileReport& report = index.opened_report();
  ASSERT_EQ(report.unreadable.size(), 1u);
  EXPECT_NE(report.unreadable[0].find("malformed rescore"), std::string::npos) << report.unreadable[0];
  const auto row = index.find(kOldEpisode);
  ASSERT_TRUE(row);
  EXPECT_TRUE(row->summary.progress.success);
  EXPECT_EQ(row->summary.predicate_version, 1);
}

TEST(Rescore, GivesTheScoreTheEpisodeGotWhenItRan) {
  const sim::Scene scene = sim::load_scene("semantic_generalization");
  const sim::Task task = sim::find_task(scene, "put_corn_in_bowl");
  sim::World world(scene);
  sim::ScriptedExpert expert(task.expert);
  sim::EpisodeOptions options;
  options.stop_on_success = true;
  const sim::EpisodeResult e = sim::run_episode(world, task, expert, 3, options);
  ASSERT_TRUE(e.progress.success);
  sim::EpisodeRecord record;
  record.summary.id = "live";
  record.summary.scene = scene.name;
  record.states = e.states;
  const Rescore again = rescore_episode(record, task, world);
  EXPECT_EQ(again.progress.success, e.progress.success);
  EXPECT_EQ(again.progress.partial, e.progress.partial);
  ASSERT_TRUE(again.first_success_state);
  EXPECT_EQ(*again.first_success_state, e.steps) << "the episode stopped on its first success";
}

TEST(Rescore, AStateOfAnotherSceneIsNamed) {
  sim::World drawer(sim::load_scene("drawer"));
  sim::World semantic(sim::load_scene("semantic_generalization"));
  sim::EpisodeRecord record;
  record.summary.id = "misfiled";
  record.states = {semantic.save_state()};
  try {
    rescore_episode(record, sim::find_task(drawer.scene(), "open_drawer"), drawer);
    FAIL();
  } catch (const sim::InputError& e) {
    EXPECT_NE(std::string(e.what()).find("episode 'misfiled'"), std::string::npos) << e.what();
  }
}

}  // namespace
}  // namespace tra::station
