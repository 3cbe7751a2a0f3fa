// Crash safety: kill -9 the station while it records, many times, at random moments. Every
// episode completed before a kill must be intact and indexed, the index must open, and no
// partial file may ever be indexed. The station records with its default (hq) review video, whose
// episodes take seconds on a loaded machine, so the rounds go on until enough episodes completed.

#include <gtest/gtest.h>
#include <sqlite3.h>

#include <filesystem>
#include <random>
#include <set>
#include <string>
#include <thread>

#include "base/station_process.h"
#include "sim/episodes/episode_file.h"
#include "store/index.h"

namespace tra::station {
namespace {

namespace fs = std::filesystem;

// episode ids listed in the index database as it was left, read without the station's code
std::set<std::string> raw_index_ids(const fs::path& database, std::string* integrity) {
  sqlite3* db = nullptr;
  std::set<std::string> ids;
  if (sqlite3_open_v2(database.c_str(), &db, SQLITE_OPEN_READONLY, nullptr) != SQLITE_OK) {
    *integrity = std::string("cannot open: ") + sqlite3_errmsg(db);
    sqlite3_close(db);
    return ids;
  }
  sqlite3_stmt* check = nullptr;
  sqlite3_prepare_v2(db, "PRAGMA integrity_check", -1, &check, nullptr);
  if (sqlite3_step(check) == SQLITE_ROW) *integrity = reinterpret_cast<const char*>(sqlite3_column_text(check, 0));
  sqlite3_finalize(check);
  sqlite3_stmt* select = nullptr;
  if (sqlite3_prepare_v2(db, "SELECT id FROM episodes", -1, &select, nullptr) == SQLITE_OK) {
    while (sqlite3_step(select) == SQLITE_ROW) {
      ids.insert(reinterpret_cast<const char*>(sqlite3_column_text(select, 0)));
    }
  }
  sqlite3_finalize(select);
  sqlite3_close(db);
  return ids;
}

std::set<std::string> complete_files(const fs::path& dir) {
  std::set<std::string> ids;
  for (const auto& entry : fs::directory_iterator(dir)) {
    const std::string name = entry.path().filename().string();
    if (name[0] != '.' && entry.path().extension() == ".h5") ids.insert(entry.path().stem().string());
  }
  return ids;
}

TEST(CrashSafety, KillNineWhileRecordingLosesNothingCompleted) {
  const fs::path dir = fresh_dir("crash");
  std::mt19937 random(20261213);
  std::uniform_int_distribution<int> wait_ms(300, 6000);
  constexpr int kMinRounds = 20, kMaxRounds = 60;
  constexpr std::size_t kEnoughEpisodes = 10;
  std::set<std::string> survived;  // every episode seen complete after some kill
  int round = 0;
  for (; round < kMaxRounds && (round < kMinRounds || survived.size() < kEnoughEpisodes); ++round) {
    {
      StationProcess station(STATION_BINARY, {"--scene", "drawer", "--recordings", dir.string(),
                                       "--autorun", "expert", "--speed", "0",
                                       "--seed", std::to_string(1000 * round)});
      std::this_thread::sleep_for(std::chrono::milliseconds(wait_ms(random)));
      ASSERT_TRUE(station.alive()) << "the station died by itself in round " << round;
      station.kill_hard();
    }
    const std::set<std::string> files = complete_files(dir);
    for (const std::string& id : survived) {
      EXPECT_TRUE(files.count(id)) << "round " << round << ": episode " << id << " vanished";
    }
    // every visible episode file is complete; every indexed one has its complete file
    for (const std::string& id : files) {
      EXPECT_NO_THROW(sim::read_episode_file(dir / (id + ".h5"))) << "round " << round << ": " << id;
    }
    std::string integrity;
    const std::set<std::string> indexed = raw_index_ids(dir / "index.sqlite", &integrity);
    if (fs::exists(dir / "index.sqlite")) {
      EXPECT_EQ(integrity, "ok") << "round " << round;
    }
    for (const std::string& id : indexed) {
      EXPECT_TRUE(files.count(id)) << "round " << round << ": indexed episode " << id << " has no complete file";
    }
    // at most the episode between its rename and its index row can be missing from the index
    int unindexed = 0;
    for (const std::string& id : files) unindexed += indexed.count(id) ? 0 : 1;
    EXPECT_LE(unindexed, 1) << "round " << round;
    survived = files;
  }
  // reopening reconciles: every complete episode is indexed, and nothing else is
  EpisodeIndex index(dir);
  std::set<std::string> indexed;
  for (const EpisodeRow& row : index.list()) indexed.insert(row.summary.id);
  EXPECT_EQ(indexed, survived);
  EXPECT_GE(survived.size(), kEnoughEpisodes) << "too few episodes completed to test anything";
  std::printf("crash safety: %zu episodes recorded over %d kills, all intact and indexed\n",
              survived.size(), round);
  fs::remove_all(dir);
}

}  // namespace
}  // namespace tra::station
