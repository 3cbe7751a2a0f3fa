#include "store/index.h"

#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <fstream>
#include <thread>

#include <gtest/gtest.h>
#include <sqlite3.h>

#include "sim/base/error.h"

namespace tra::station {
namespace {

namespace fs = std::filesystem;

// a small episode file (no frames) in `dir`; returns its summary
sim::EpisodeSummary write_episode(const fs::path& dir, const std::string& id,
                                  const std::string& task = "open_drawer", bool success = true,
                                  const std::string& driver = "expert",
                                  const std::string& started_at = "2026-12-13T06:15:00.000Z",
                                  const std::string& conditioning = "",
                                  const std::string& instruction = "open the drawer") {
  sim::EpisodeRecord r;
  sim::EpisodeSummary& s = r.summary;
  s.id = id;
  s.scene = "drawer";
  s.task = task;
  s.instruction = instruction;
  s.driver = driver;
  s.conditioning = conditioning;
  s.kind = driver == "teleop" ? "demo" : "eval";
  s.seed = 3;
  s.started_at = started_at;
  s.steps = 2;
  s.progress = {success, success ? 1.0 : 0.5, {{"a", true, ""}, {"b", success, ""}}};
  if (task == "close_drawer") s.start = {{"put_mushroom_in_drawer"}, true, false, false, 0.005};
  r.states.assign(3, sim::WorldState{{1.0, 2.0}});
  r.actions.assign(2, sim::Action{});
  r.proprio.assign(3, sim::Proprio{});
  r.step_wall_s.assign(2, 0.2);
  r.sub_goals_met.assign(3, {1, std::uint8_t(success)});
  sim::write_episode_file(r, dir / (id + ".h5"));
  return s;
}

template <typename F>
std::string input_error_of(F&& f) {
  try {
    f();
  } catch (const sim::InputError& e) {
    return e.what();
  }
  return "(no InputError)";
}

std::vector<std::string> ids_of(const std::vector<EpisodeRow>& rows) {
  std::vector<std::string> ids;
  for (const auto& row : rows) ids.push_back(row.summary.id);
  return ids;
}

class IndexTest : public ::testing::Test {
 protected:
  void SetUp() override {
    fs::remove_all(dir_);
    fs::create_directories(dir_);
  }
  void TearDown() override { fs::remove_all(dir_); }

  fs::path dir_ = fs::temp_directory_path() / ("tra_index_" + std::to_string(::getpid()));
};

TEST_F(IndexTest, AddsListsFiltersAndFindsEpisodesNewestFirst) {
  EpisodeIndex index(dir_);
  index.add(write_episode(dir_, "a", "open_drawer", true, "expert", "2026-12-13T06:00:00.000Z"));
  index.add(write_episode(dir_, "b", "close_drawer", false, "teleop", "2026-12-13T07:00:00.000Z"));
  index.add(write_episode(dir_, "c", "open_drawer", false, "expert", "2026-12-13T08:00:00.000Z"));

  EXPECT_EQ(ids_of(index.list()), (std::vector<std::string>{"c", "b", "a"}));
  EpisodeFilter by_task;
  by_task.task = "open_drawer";
  EXPECT_EQ(ids_of(index.list(by_task)), (std::vector<std::string>{"c", "a"}));
  EpisodeFilter failed_expert;
  failed_expert.driver = "expert";
  failed_expert.success = false;
  EXPECT_EQ(ids_of(index.list(failed_expert)), (std::vector<std::string>{"c"}));
  EpisodeFilter demos;
  demos.kind = "demo";
  EXPECT_EQ(ids_of(index.list(demos)), (std::vector<std::string>{"b"}));
  EpisodeFilter page;
  page.limit = 1;
  page.offset = 1;
  EXPECT_EQ(ids_of(index.list(page)), (std::vector<std::string>{"b"}));

  const auto row = index.find("b");
  ASSERT_TRUE(row.has_value());
  EXPECT_EQ(row->summary.task, "close_drawer");
  EXPECT_EQ(row->summary.progress.partial, 0.5);
  ASSERT_EQ(row->summary.progress.sub_goals.size(), 2u);
  EXPECT_EQ(row->summary.progress.sub_goals[1].description, "b");
  EXPECT_FALSE(row->summary.progress.sub_goals[1].met);
  EXPECT_EQ(row->summary.start, (sim::EpisodeSummary::Start{{"put_mushroom_in_drawer"}, true, false, false, 0.005}));
  EXPECT_EQ(index.find("a")->summary.start, sim::EpisodeSummary::Start{});
  EXPECT_EQ(row->file, dir_ / "b.h5");
  EXPECT_FALSE(row->human.has_value());
  EXPECT_FALSE(index.find("zzz").has_value());
  EXPECT_FALSE(index.find("../../etc/passwd").has_value());

  // adding again replaces the row
  index.add(write_episode(dir_, "b", "close_drawer", true, "teleop", "2026-12-13T07:00:00.000Z"));
  EXPECT_EQ(index.list().size(), 3u);
  EXPECT_TRUE(index.find("b")->summary.progress.success);

  // "policy" stands for every checkpoint's driver; a full name for that one alone
  index.add(write_episode(dir_, "p1", "open_drawer", true, "policy:tra-0042", "2026-12-13T05:00:00.000Z"));
  index.add(write_episode(dir_, "p2", "open_drawer", true, "policy:gcbc-7", "2026-12-13T04:00:00.000Z"));
  EpisodeFilter policies;
  policies.driver = "policy";
  EXPECT_EQ(ids_of(index.list(policies)), (std::vector<std::string>{"p1", "p2"}));
  policies.driver = "policy:gcbc-7";
  EXPECT_EQ(ids_of(index.list(policies)), (std::vector<std::string>{"p2"}));
  policies.driver = "polic";
  EXPECT_TRUE(index.list(policies).empty());
}

TEST_F(IndexTest, ListsByThePhysicsEngineThatSimulatedTheEpisode) {
  EpisodeIndex index(dir_);
  sim::EpisodeSummary mujoco = write_episode(dir_, "m", "open_drawer", true, "expert", "2026-12-13T06:00:00.000Z");
  index.add(mujoco);
  sim::EpisodeSummary bullet = write_episode(dir_, "b", "open_drawer", true, "expert", "2026-12-13T07:00:00.000Z");
  bullet.physics = "bullet";  // as the file would say: write it so
  {
    sim::EpisodeRecord r = sim::read_episode_file(dir_ / "b.h5");
    r.summary.physics = "bullet";
    sim::write_episode_file(r, dir_ / "b.h5");
  }
  index.add(bullet);
  EpisodeFilter by_engine;
  by_engine.physics = "bullet";
  EXPECT_EQ(ids_of(index.list(by_engine)), (std::vector<std::string>{"b"}));
  by_engine.physics = "mujoco";
  EXPECT_EQ(ids_of(index.list(by_engine)), (std::vector<std::string>{"m"}));
  EXPECT_EQ(index.find("b")->summary.physics, "bullet");
  // a rebuild reads it from the files
  EpisodeIndex rebuilt(dir_);
  rebuilt.rebuild();
  EXPECT_EQ(rebuilt.find("b")->summary.physics, "bullet");
  EXPECT_EQ(rebuilt.find("m")->summary.physics, "mujoco");
}

TEST_F(IndexTest, ListsByTextTheInstructionContainsInAnyCase) {
  EpisodeIndex index(dir_);
  const auto add = [&](const std::string& id, const std::string& driver,
                       const std::string& started_at, const std::string& instruction) {
    index.add(write_episode(dir_, id, "open_drawer", true, driver, started_at, "", instruction));
  };
  add("typed", "policy:tra-0042", "2026-12-13T08:00:00.000Z", "Open the DRAWER slowly");
  add("task", "teleop", "2026-12-13T07:00:00.000Z", "open the drawer");
  add("odd", "policy:tra-0042", "2026-12-13T06:00:00.000Z", "put 100% of it_in the bowl");
  const auto ids = [&](const std::string& instruction) {
    EpisodeFilter filter;
    filter.instruction = instruction;
    return ids_of(index.list(filter));
  };
  EXPECT_EQ(ids("drawer"), (std::vector<std::string>{"typed", "task"}));
  EXPECT_EQ(ids("oPEN tHE dRAWER"), (std::vector<std::string>{"typed", "task"}));
  EXPECT_EQ(ids("slowly"), std::vector<std::string>{"typed"});
  EXPECT_TRUE(ids("close the drawer").empty());
  // the text is a value, never a pattern or SQL: wildcards and quotes stand for themselves
  EXPECT_EQ(ids("%"), std::vector<std::string>{"odd"});
  EXPECT_EQ(ids("t_i"), std::vector<std::string>{"odd"});
  EXPECT_TRUE(ids("o_en").empty());
  EXPECT_TRUE(ids("' OR 1=1 --").empty());
  // with the other filters
  EpisodeFilter both;
  both.instruction = "drawer";
  both.driver = "policy";
  EXPECT_EQ(ids_of(index.list(both)), std::vector<std::string>{"typed"});
  // the instruction survives a rebuild from the files
  index.rebuild();
  EXPECT_EQ(ids("SLOWLY"), std::vector<std::string>{"typed"});
}

TEST_F(IndexTest, HumanScoresGoToTheScoresFileAndSurviveARebuild) {
  EpisodeIndex index(dir_);
  index.add(write_episode(dir_, "ep"));
  const HumanScore first = index.add_human_score("ep", "partial", "gripper slipped", "alice");
  index.add_human_score("ep", "success", "née: ✓", "bob");
  EXPECT_EQ(first.episode_id, "ep");
  EXPECT_EQ(first.scored_at.size(), std::string("2026-12-13T06:15:00.123Z").size());

  std::ifstream in(dir_ / "ep.scores.jsonl");
  std::string line;
  int lines = 0;
  while (std::getline(in, line)) ++lines;
  EXPECT_EQ(lines, 2);

  const auto check = [](const EpisodeIndex& i) {
    const std::vector<HumanScore> scores = i.human_scores("ep");
    ASSERT_EQ(scores.size(), 2u);
    EXPECT_EQ(scores[0].label, "partial");
    EXPECT_EQ(scores[0].note, "gripper slipped");
    EXPECT_EQ(scores[1].note, "née: ✓");
    EXPECT_EQ(scores[1].scorer, "bob");
    ASSERT_TRUE(i.find("ep")->human.has_value());
    EXPECT_EQ(i.find("ep")->human->label, "success");  // the latest
  };
  check(index);
  const ReconcileReport report = index.rebuild();
  EXPECT_EQ(report.indexed, 1);
  check(index);
  // and survive losing the database altogether
  fs::remove(dir_ / "index.sqlite");
  fs::remove(dir_ / "index.sqlite-wal");
  fs::remove(dir_ / "index.sqlite-shm");
  check(EpisodeIndex(dir_));
}

TEST_F(IndexTest, AnIndexOfTheSchemaBeforeConditioningIsRebuiltFromTheFilesKeepingHumanScores) {
  {
    EpisodeIndex index(dir_);
    index.add(write_episode(dir_, "ep", "open_drawer", true, "policy:tra", "2026-12-13T06:15:00.000Z",
                            "goal"));
    index.add_human_score("ep", "partial", "slow", "alice");
    EXPECT_EQ(index.find("ep")->summary.conditioning, "goal");
  }
  // the database as version 2 left it: no conditioning column
  {
    sqlite3* raw = nullptr;
    ASSERT_EQ(sqlite3_open((dir_ / "index.sqlite").c_str(), &raw), SQLITE_OK);
    const std::unique_ptr<sqlite3, decltype(&sqlite3_close)> db(raw, &sqlite3_close);
    ASSERT_EQ(sqlite3_exec(db.get(), R"sql(
DROP TABLE episodes;
CREATE TABLE episodes (
  id TEXT PRIMARY KEY,
  scene TEXT NOT NULL, task TEXT NOT NULL, instruction TEXT NOT NULL, driver TEXT NOT NULL,
  checkpoint TEXT NOT NULL, kind TEXT NOT NULL, seed INTEGER NOT NULL, started_at TEXT NOT NULL,
  wall_s REAL NOT NULL, steps INTEGER NOT NULL, success INTEGER NOT NULL, partial REAL NOT NULL,
  sub_goals TEXT NOT NULL, error TEXT, has_goal_image INTEGER NOT NULL, cameras TEXT NOT NULL,
  frame_width INTEGER NOT NULL, frame_height INTEGER NOT NULL, control_hz REAL NOT NULL,
  predicate_version INTEGER NOT NULL, recorded_score TEXT,
  file_inode INTEGER NOT NULL, file_mtime_ns INTEGER NOT NULL, file_bytes INTEGER NOT NULL,
  scores_bytes INTEGER NOT NULL
);
PRAGMA user_version = 2;
)sql",
                           nullptr, nullptr, nullptr),
              SQLITE_OK)
        << sqlite3_errmsg(db.get());
  }
  EpisodeIndex index(dir_);
  EXPECT_EQ(index.opened_report().indexed, 1);
  const std::optional<EpisodeRow> row = index.find("ep");
  ASSERT_TRUE(row.has_value());
  EXPECT_EQ(row->summary.conditioning, "goal");
  ASSERT_TRUE(row->human.has_value());
  EXPECT_EQ(row->human->label, "partial");
  EXPECT_EQ(index.human_scores("ep").size(), 1u);
}

TEST_F(IndexTest, ListsByTheLatestHumanLabelOrTheUnscored) {
  EpisodeIndex index(dir_);
  for (const char* id : {"a", "b", "c"}) index.add(write_episode(dir_, id));
  index.add_human_score("a", "fail", "", "alice");
  index.add_human_score("a", "success", "on second look", "alice");
  index.add_human_score("b", "fail", "", "bob");
  auto ids = [&](const std::string& human) {
    EpisodeFilter filter;
    filter.human = human;
    std::vector<std::string> out;
    for (const EpisodeRow& row : index.list(filter)) out.push_back(row.summary.id);
    std::sort(out.begin(), out.end());
    return out;
  };
  EXPECT_EQ(ids("success"), std::vector<std::string>{"a"});
  EXPECT_EQ(ids("fail"), std::vector<std::string>{"b"});  // a's fail was superseded
  EXPECT_TRUE(ids("partial").empty());
  EXPECT_EQ(ids("none"), std::vector<std::string>{"c"});
  try {
    ids("great");
    FAIL() << "an unknown label was accepted";
  } catch (const sim::InputError& e) {
    EXPECT_NE(std::string(e.what()).find("human label 'great'"), std::string::npos) << e.what();
  }
}

TEST_F(IndexTest, ScoresWrittenButNotIndexedBeforeACrashAreRecoveredOnOpen) {
  {
    EpisodeIndex index(dir_);
    index.add(write_episode(dir_, "ep"));
    index.add_human_score("ep", "fail", "", "cli");
  }
  std::ofstream(dir_ / "ep.scores.jsonl", std::ios::app)
      << R"({"label":"success","note":"late","scorer":"x","scored_at":"2026-12-13T06:15:00.000Z"})"
      << "\n{\"label\":\"succ";  // a line cut short
  EpisodeIndex index(dir_);
  const auto scores = index.human_scores("ep");
  ASSERT_EQ(scores.size(), 2u);
  EXPECT_EQ(scores[1].note, "late");
  ASSERT_EQ(index.opened_report().unreadable.size(), 1u);
  EXPECT_NE(index.opened_report().unreadable[0].find("ep.scores.jsonl: line 3 skipped"),
            std::string::npos)
      << index.opened_report().unreadable[0];
}

TEST_F(IndexTest, BadScoresAndIdsAreRejected) {
  EpisodeIndex index(dir_);
  index.add(write_episode(dir_, "ep"));
  EXPECT_NE(input_error_of([&] {
              index.add_human_score("ep", "great", "", "cli");
            }).find("label 'great': expected success, partial or fail"),
            std::string::npos);
  EXPECT_NE(input_error_of([&] {
              index.add_human_score("nope", "fail", "", "cli");
            }).find("episode 'nope': not in the index"),
            std::string::npos);
  EXPECT_NE(input_error_of([&] {
              index.add_human_score("ep", "fail", std::string(2001, 'n'), "cli");
            }).find("note of 2001 bytes"),
            std::string::npos);
  EXPECT_NE(input_error_of([&] {
              index.add_human_score("ep", "fail", "\xff\xfe", "cli");
            }).find("not UTF-8"),
            std::string::npos);
  for (const char* bad : {"../../etc/passwd", "", "a.b"}) {
    EXPECT_NE(input_error_of([&] {
                index.add_human_score(bad, "fail", "", "cli");
              }).find("episode id '" + std::string(bad) + "'"),
              std::string::npos);
    EXPECT_THROW(index.episode_path(bad), sim::InputError);
    EXPECT_THROW(index.video_path(bad), sim::InputError);
    EXPECT_THROW(index.human_scores(bad), sim::InputError);
  }
  sim::EpisodeSummary without_file;
  without_file.id = "missing";
  EXPECT_NE(input_error_of([&] { index.add(without_file); }).find("episode 'missing': no file"),
            std::string::npos);
  EXPECT_FALSE(fs::exists(dir_ / ".." / ".." / "etc" / "passwd.scores.jsonl"));
  EXPECT_TRUE(index.human_scores("ep").empty());
  EXPECT_EQ(index.episode_path("ep"), dir_ / "ep.h5");
  EXPECT_EQ(index.video_path("ep"), dir_ / "ep.mp4");
}

TEST_F(IndexTest, OpeningReconcilesTheIndexWithTheFolder) {
  {
    EpisodeIndex index(dir_);
    index.add(write_episode(dir_, "kept"));
    index.add(write_episode(dir_, "deleted"));
  }
  // while the index is closed: one file written, one deleted, a crash's leftovers
  write_episode(dir_, "written_while_closed");
  fs::remove(dir_ / "deleted.h5");
  std::ofstream(dir_ / ".crashed.h5.tmp") << "partial";
  fs::last_write_time(dir_ / ".crashed.h5.tmp",
                      fs::file_time_type::clock::now() - std::chrono::hours(1));
  std::ofstream(dir_ / ".in_progress.h5.tmp") << "being written by another process";
  std::ofstream(dir_ / "broken.h5") << "not hdf5";
  std::ofstream(dir_ / "not an id.h5") << "";

  EpisodeIndex index(dir_);
  const ReconcileReport& report = index.opened_report();
  EXPECT_EQ(report.indexed, 1);
  EXPECT_EQ(report.removed, 1);
  EXPECT_EQ(report.temporaries_deleted, 1);
  ASSERT_EQ(report.unreadable.size(), 2u);
  const std::string unreadable = report.unreadable[0] + " | " + report.unreadable[1];
  EXPECT_NE(unreadable.find("broken.h5': not a readable HDF5 file"), std::string::npos)
      << unreadable;
  EXPECT_NE(unreadable.find("not an id.h5: the name is not an episode id"), std::string::npos)
      << unreadable;
  EXPECT_TRUE(report.database_recovered.empty());
  EXPECT_FALSE(fs::exists(dir_ / ".crashed.h5.tmp"));
  EXPECT_TRUE(fs::exists(dir_ / ".in_progress.h5.tmp"));
  EXPECT_EQ(ids_of(index.list()), (std::vector<std::string>{"written_while_closed", "kept"}));

  // a file rewritten while closed is indexed again
  write_episode(dir_, "kept", "close_drawer");
  EpisodeIndex reopened(dir_);
  EXPECT_EQ(reopened.opened_report().indexed, 1);
  EXPECT_EQ(reopened.find("kept")->summary.task, "close_drawer");
}

TEST_F(IndexTest, ACorruptDatabaseIsMovedAsideAndRebuilt) {
  {
    EpisodeIndex index(dir_);
    index.add(write_episode(dir_, "ep"));
    index.add_human_score("ep", "success", "", "cli");
  }
  fs::remove(dir_ / "index.sqlite-wal");
  fs::remove(dir_ / "index.sqlite-shm");
  {
    std::ofstream out(dir_ / "index.sqlite", std::ios::binary | std::ios::trunc);
    for (int i = 0; i < 4096; ++i) out.put(static_cast<char>((i * 7919) % 251));
  }
  EpisodeIndex index(dir_);
  EXPECT_NE(index.opened_report().database_recovered.find("moved to index.sqlite.corrupt-"),
            std::string::npos)
      << index.opened_report().database_recovered;
  EXPECT_EQ(index.opened_report().indexed, 1);
  EXPECT_EQ(ids_of(index.list()), std::vector<std::string>{"ep"});
  EXPECT_EQ(index.human_scores("ep").size(), 1u);
  int moved_aside = 0;
  for (const auto& entry : fs::directory_iterator(dir_)) {
    moved_aside += entry.path().filename().string().starts_with("index.sqlite.corrupt-");
  }
  EXPECT_EQ(moved_aside, 1);
}

TEST_F(IndexTest, StatsCountAutomaticAndHumanSuccessPerSceneTaskAndDriver) {
  EpisodeIndex index(dir_);
  index.add(write_episode(dir_, "a", "open_drawer", true, "expert"));
  index.add(write_episode(dir_, "b", "open_drawer", false, "expert"));
  index.add(write_episode(dir_, "c", "open_drawer", true, "teleop"));
  index.add(write_episode(dir_, "d", "close_drawer", true, "expert"));
  index.add_human_score("a", "fail", "", "cli");
  index.add_human_score("a", "success", "on second look", "cli");
  index.add_human_score("b", "success", "", "cli");

  const std::vector<TaskDriverStats> stats = index.stats();
  ASSERT_EQ(stats.size(), 3u);
  EXPECT_EQ(stats[0].task, "close_drawer");
  EXPECT_EQ(stats[1].task, "open_drawer");
  EXPECT_EQ(stats[1].driver, "expert");
  EXPECT_EQ(stats[1].episodes, 2);
  EXPECT_EQ(stats[1].successes, 1);
  EXPECT_DOUBLE_EQ(stats[1].mean_partial, 0.75);
  EXPECT_EQ(stats[1].human_scored, 2);
  EXPECT_EQ(stats[1].human_successes, 2);  // a's latest score counts, not both
  EXPECT_EQ(stats[2].driver, "teleop");
  EXPECT_EQ(stats[2].human_scored, 0);
}

TEST_F(IndexTest, AddingFromOneThreadWhileAnotherListsKeepsEveryRow) {
  EpisodeIndex index(dir_);
  constexpr int kEpisodes = 40;
  std::vector<sim::EpisodeSummary> summaries;
  for (int i = 0; i < kEpisodes; ++i)
    summaries.push_back(write_episode(dir_, "ep" + std::to_string(i)));

  std::atomic<bool> done = false;
  std::size_t largest_seen = 0;
  std::thread reader([&] {
    while (!done) largest_seen = std::max(largest_seen, index.list().size());
  });
  for (const auto& s : summaries) index.add(s);
  done = true;
  reader.join();
  EXPECT_EQ(index.list().size(), static_cast<std::size_t>(kEpisodes));
  EXPECT_LE(largest_seen, static_cast<std::size_t>(kEpisodes));
}

}  // namespace
}  // namespace tra::station
