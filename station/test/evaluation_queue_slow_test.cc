// The evaluation queue and the arena of the real `station serve`, driven over its REST API: a job
// killed with the station (kill -9) resumes after a restart and its table is an uninterrupted
// run's, episode by episode; cancel and retry; submissions refused by name; both episodes of an
// arena comparison start from the same state, bit for bit, with the assignment hidden until the
// verdict; the leaderboard and `station leaderboard` count it.

#include <gtest/gtest.h>

#include <chrono>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <string>
#include <thread>

#include <nlohmann/json.hpp>

#include "base/station_process.h"
#include "eval/runner.h"
#include "net/ws_client.h"
#include "sim/episodes/episode_file.h"

namespace tra::station {
namespace {

namespace fs = std::filesystem;
using nlohmann::json;

const std::string kHost = "127.0.0.1";
const std::string kStation = STATION_BINARY;
const std::map<std::string, std::string> kJson = {{"Content-Type", "application/json"}};

class EvaluationQueueTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    dir_ = new fs::path(fresh_dir("evaluation-queue"));
    const std::string demos = (*dir_ / "demos").string();
    const auto [status, output] = run_command(kStation + " demos --scene drawer --tasks training --episodes-per-task 2 --no-frames --out " + demos);
    ASSERT_EQ(status, 0) << output;
    for (const char* method : {"tra", "lcbc"}) {
      const auto [trained, log] = run_command(kStation + " train --method " + method + " --data " + demos +
                                              " --steps 60 --batch 32 --warmup 0 --log-every 60 --threads 1 --out " +
                                              (*dir_ / (std::string("q-") + method + ".pt")).string());
      ASSERT_EQ(trained, 0) << log;
    }
  }
  static void TearDownTestSuite() {
    fs::remove_all(*dir_);
    delete dir_;
  }

  // `station serve` with both checkpoints over the store `recordings`
  static std::unique_ptr<StationProcess> serve(const fs::path& recordings) {
    return std::make_unique<StationProcess>(
        kStation, std::vector<std::string>{"--scene", "drawer", "--recordings", recordings.string(), "--stream-size",
                                           "160x120", "--fps", "5", "--policy", (*dir_ / "q-tra.pt").string(),
                                           "--policy", (*dir_ / "q-lcbc.pt").string()});
  }

  static json call(const StationProcess& s, const std::string& target, const std::string& method = "GET",
                   const json& body = nullptr, int expected = 0) {
    const HttpResult r = http_request(kHost, s.port(), target, method, body.is_null() ? "" : body.dump(), kJson);
    if (expected) {
      EXPECT_EQ(r.status, expected) << method << " " << target << ": " << r.body;
    }
    return json::parse(r.body);
  }

  // polls GET target until `done` holds of its JSON (60 s at most)
  template <typename Pred>
  static json wait_for(const StationProcess& s, const std::string& target, Pred done, int seconds = 120) {
    json last;
    for (int i = 0; i < seconds * 5; ++i) {
      last = call(s, target);
      if (done(last)) return last;
      std::this_thread::sleep_for(std::chrono::milliseconds(200));
    }
    ADD_FAILURE() << "gave up waiting on " << target << ": " << last.dump();
    return last;
  }

  static inline fs::path* dir_ = nullptr;
};

const json kJob = {{"suite", "drawer:open_drawer,drawer:close_drawer"},
                   {"policies", {"q-tra", "q-lcbc"}},
                   {"seeds", "1000-1002"},
                   {"conditioning", "language"}};

// the processes whose command line names `text` (read from /proc, so that no shell of ours counts)
int processes_naming(const std::string& text) {
  int count = 0;
  for (const fs::directory_entry& entry : fs::directory_iterator("/proc")) {
    std::ifstream in(entry.path() / "cmdline");
    const std::string line((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
    if (line.find(text) != std::string::npos) ++count;
  }
  return count;
}

TEST_F(EvaluationQueueTest, AJobKilledWithTheStationResumesAndItsTableIsAnUninterruptedRuns) {
  const fs::path recordings = *dir_ / "killed";
  auto station = serve(recordings);
  const json submitted = call(*station, "/api/jobs", "POST", kJob, 201);
  ASSERT_EQ(submitted["state"], "queued");
  ASSERT_EQ(submitted["episodes"], 12);
  const std::string id = submitted["id"];
  const json running = wait_for(*station, "/api/jobs/" + id, [](const json& j) { return j["done"].get<int>() >= 3; });
  ASSERT_LT(running["done"].get<int>(), 12) << "the job ended before the kill: nothing was interrupted";
  station->kill_hard();
  // the job's eval processes (its parent and its worker) die with the station
  const std::string run_folder = (recordings / "jobs" / id / "run").string();
  for (int i = 0; i < 50 && processes_naming(run_folder) > 0; ++i) std::this_thread::sleep_for(std::chrono::milliseconds(100));
  EXPECT_EQ(processes_naming(run_folder), 0);
  const int rows_at_kill = static_cast<int>(eval::read_rows(eval::RunFolder(run_folder)).size());

  station = serve(recordings);
  const json resumed = wait_for(*station, "/api/jobs/" + id, [](const json& j) { return j["state"] == "completed"; }, 240);
  EXPECT_EQ(resumed["attempts"], 2);
  EXPECT_EQ(resumed["done"], 12);
  EXPECT_GE(rows_at_kill, 3);
  // every episode recorded once: no index run twice, no episode file twice
  EXPECT_EQ(call(*station, "/api/episodes?suite_run=" + id)["count"], 12);
  const json suite = call(*station, "/api/suites/" + id, "GET", nullptr, 200);
  EXPECT_EQ(suite["outcomes"].size(), 12u);

  // the same job as one uninterrupted `station eval`
  const fs::path whole = *dir_ / "uninterrupted";
  const auto [status, output] = run_command(
      kStation + " eval --suite drawer:open_drawer,drawer:close_drawer --policy " + (*dir_ / "q-tra.pt").string() +
      " --policy " + (*dir_ / "q-lcbc.pt").string() + " --seeds 1000-1002 --conditioning language --workers 1 --out " +
      whole.string());
  ASSERT_EQ(status, 0) << output;
  const auto interrupted_rows = eval::read_rows(eval::RunFolder(run_folder));
  const auto whole_rows = eval::read_rows(eval::RunFolder(whole));
  ASSERT_EQ(interrupted_rows.size(), whole_rows.size());
  for (const auto& [index, row] : whole_rows) {
    const eval::EpisodeRow& other = interrupted_rows.at(index);
    EXPECT_EQ(other.success, row.success) << "episode " << index;
    EXPECT_DOUBLE_EQ(other.partial, row.partial) << "episode " << index;
    EXPECT_EQ(other.steps, row.steps) << "episode " << index;
  }
}

TEST_F(EvaluationQueueTest, ACancelledJobStopsItsProcessesAndARetryFinishesIt) {
  const fs::path recordings = *dir_ / "cancel";
  auto station = serve(recordings);
  const std::string first = call(*station, "/api/jobs", "POST", kJob, 201)["id"];
  const std::string second = call(*station, "/api/jobs", "POST", kJob, 201)["id"];
  // the second waits behind the first: cancelled while queued, it never starts
  EXPECT_EQ(call(*station, "/api/jobs/" + second, "DELETE", nullptr, 200)["state"], "cancelled");
  wait_for(*station, "/api/jobs/" + first, [](const json& j) { return j["done"].get<int>() >= 1; });
  const json cancelled = call(*station, "/api/jobs/" + first, "DELETE", nullptr, 200);
  EXPECT_EQ(cancelled["state"], "cancelled");
  const int done_then = cancelled["done"];
  EXPECT_EQ(processes_naming((recordings / "jobs" / first / "run").string()), 0);
  const std::string again = call(*station, "/api/jobs/" + first, "DELETE", nullptr, 400)["error"];
  EXPECT_NE(again.find("has ended (cancelled)"), std::string::npos) << again;
  EXPECT_EQ(call(*station, "/api/jobs/" + second)["started_at"], "");

  EXPECT_EQ(call(*station, "/api/jobs/" + first + "/retry", "POST", nullptr, 200)["state"], "queued");
  const json finished = wait_for(*station, "/api/jobs/" + first, [](const json& j) { return j["state"] == "completed"; }, 240);
  EXPECT_EQ(finished["done"], 12);
  EXPECT_GE(done_then, 1);
  EXPECT_EQ(call(*station, "/api/episodes?suite_run=" + first)["count"], 12);
  const json list = call(*station, "/api/jobs");
  ASSERT_EQ(list["count"], 2);
  EXPECT_EQ(list["jobs"][0]["id"], second);  // newest first
}

TEST_F(EvaluationQueueTest, ASubmissionIsRefusedNamingWhatIsWrongAndTheStationGoesOn) {
  auto station = serve(*dir_ / "refused");
  const auto refused = [&](json job, const std::string& expected) {
    const std::string error = call(*station, "/api/jobs", "POST", job, 400)["error"];
    EXPECT_NE(error.find(expected), std::string::npos) << error;
  };
  json job = kJob;
  job["colour"] = "red";
  refused(job, "unknown field 'colour'");
  refused({{"suite", "drawer:fly"}, {"policies", {"q-tra"}}}, "unknown task 'fly'");
  refused({{"suite", "drawer:open_drawer"}, {"policies", {"nope"}}}, "no policy 'nope' (the station has: q-tra, q-lcbc)");
  refused({{"suite", "drawer:open_drawer"}, {"policies", {"q-tra"}}, {"seeds", "9-3"}}, "'seeds': expected a range");
  refused({{"suite", "drawer:open_drawer"}, {"policies", {"q-tra"}}, {"conditioning", "telepathy"}}, "'conditioning'");
  refused({{"suite", "drawer:open_drawer"}, {"policies", json::array()}}, "'policies'");
  refused({{"suite", "drawer:open_drawer"}, {"policies", {"q-tra"}}, {"instructions", {{{"task", "open_drawer"}}}}},
          "'instructions'");
  EXPECT_EQ(call(*station, "/api/jobs/job-999999").value("error", ""), "no job 'job-999999'");
  EXPECT_EQ(call(*station, "/api/jobs")["count"], 0);
  EXPECT_EQ(http_request(kHost, station->port(), "/api/health").status, 200);
}

TEST_F(EvaluationQueueTest, ARemotePolicyPassesItsConnectionTestAndAJobEvaluatesIt) {
  StationProcess server(kStation, {"--protocol", "openpi"}, {"policy-serve", (*dir_ / "q-tra.pt").string()});
  auto station = serve(*dir_ / "remote");
  const std::string spec = "openpi:ws://127.0.0.1:" + std::to_string(server.port()) + ",name=pi";
  const json passed = call(*station, "/api/policies/test", "POST", {{"remote", spec}}, 200);
  EXPECT_TRUE(passed["ok"].get<bool>()) << passed.dump();
  EXPECT_GT(passed["latency_ms"].get<double>(), 0);
  EXPECT_EQ(passed["action"].size(), 7u);
  // nothing listens on the server's port + 1: the test says so, and the station goes on
  const json failed = call(*station, "/api/policies/test", "POST",
                           {{"remote", "openpi:ws://127.0.0.1:" + std::to_string(server.port() + 1) + ",name=gone,timeout=2"}}, 200);
  EXPECT_FALSE(failed["ok"].get<bool>());
  EXPECT_NE(failed["error"].get<std::string>().find("remote policy 'gone'"), std::string::npos) << failed.dump();
  const std::string bad = call(*station, "/api/policies/test", "POST", {{"remote", "telnet://x"}}, 400)["error"];
  EXPECT_NE(bad.find("unknown protocol 'telnet'"), std::string::npos) << bad;

  const json job = call(*station, "/api/jobs", "POST",
                        {{"suite", "drawer:open_drawer"}, {"remote_policies", {spec}}, {"policies", {"q-lcbc"}},
                         {"seeds", "1000-1000"}, {"conditioning", "language"}}, 201);
  const json done = wait_for(*station, "/api/jobs/" + job["id"].get<std::string>(),
                             [](const json& j) { return j["state"] == "completed" || j["state"] == "failed"; });
  ASSERT_EQ(done["state"], "completed") << done.dump();
  EXPECT_EQ(done["done"], 2);
  EXPECT_EQ(call(*station, "/api/episodes?suite_run=" + job["id"].get<std::string>() + "&driver=remote:pi")["count"], 1);
}

TEST_F(EvaluationQueueTest, BothEpisodesOfAComparisonStartFromTheSameStateAndTheLabelsStayHiddenUntilTheVerdict) {
  const fs::path recordings = *dir_ / "arena";
  auto station = serve(recordings);
  // the lcbc checkpoint takes no goal: one policy is no comparison
  const std::string lone = call(*station, "/api/arena", "POST", {{"scene", "drawer"}, {"task", "open_drawer"}, {"conditioning", "goal"}}, 400)["error"];
  EXPECT_NE(lone.find("a comparison needs two"), std::string::npos) << lone;

  json leaderboard_before = call(*station, "/api/leaderboard");
  EXPECT_EQ(leaderboard_before["overall"]["comparisons"], 0);
  double leader_strength = 0;
  for (int round = 1; round <= 2; ++round) {
    const json started = call(*station, "/api/arena", "POST",
                              {{"scene", "drawer"}, {"task", "close_drawer"}, {"instruction", "shut the drawer"},
                               {"evaluator", "tester"}}, 201);
    const std::string id = started["id"];
    const json ready = wait_for(*station, "/api/arena/" + id, [](const json& c) { return c["state"] != "running"; });
    ASSERT_EQ(ready["state"], "ready") << ready.dump();
    // the comparison as the API shows it, alone and in the list
    std::string shown = ready.dump();
    for (const json& c : call(*station, "/api/arena")["comparisons"]) {
      if (c["id"] == id) shown += c.dump();
    }
    EXPECT_EQ(shown.find("q-tra"), std::string::npos) << shown;
    EXPECT_EQ(shown.find("q-lcbc"), std::string::npos) << shown;
    EXPECT_FALSE(ready.contains("assignment"));
    const HttpResult video = http_request(kHost, station->port(), "/api/arena/" + id + "/A/video");
    EXPECT_EQ(video.status, 200);
    EXPECT_GT(video.body.size(), 1000u);

    // the evaluator here prefers q-tra, wherever the draw put it (the record on disk says)
    std::ifstream record(recordings / "arena" / (id + ".json"));
    const bool tra_is_a = json::parse(record)["assignment"]["A"] == "q-tra";
    const json judged = call(*station, "/api/arena/" + id + "/verdict", "POST",
                             {{"score_a", tra_is_a ? 90 : 20}, {"score_b", tra_is_a ? 20 : 90},
                              {"preference", tra_is_a ? "A" : "B"}, {"note", "it shut it"}, {"evaluator", "tester"}}, 201);
    ASSERT_TRUE(judged.contains("assignment"));
    EXPECT_NE(judged["assignment"]["A"], judged["assignment"]["B"]);
    EXPECT_EQ(call(*station, "/api/arena/" + id)["verdict"]["preference"], tra_is_a ? "A" : "B");
    const std::string twice = call(*station, "/api/arena/" + id + "/verdict", "POST",
                                   {{"score_a", 1}, {"score_b", 2}, {"preference", "A"}}, 400)["error"];
    EXPECT_NE(twice.find("is judged, not ready"), std::string::npos) << twice;

    // the two recorded episodes: other drivers, the same seed, the same first state to the byte
    const json a = call(*station, "/api/episodes/" + judged["episodes"]["A"].get<std::string>(), "GET", nullptr, 200);
    const json b = call(*station, "/api/episodes/" + judged["episodes"]["B"].get<std::string>(), "GET", nullptr, 200);
    EXPECT_NE(a["driver"], b["driver"]);
    EXPECT_EQ(a["instruction"], "shut the drawer");
    const sim::EpisodeRecord ra = sim::read_episode_file(recordings / (a["id"].get<std::string>() + ".h5"), sim::EpisodeContent::kWithoutFrames);
    const sim::EpisodeRecord rb = sim::read_episode_file(recordings / (b["id"].get<std::string>() + ".h5"), sim::EpisodeContent::kWithoutFrames);
    ASSERT_FALSE(ra.states.empty());
    ASSERT_FALSE(rb.states.empty());
    EXPECT_EQ(ra.summary.seed, rb.summary.seed);
    const std::vector<double>& sa = ra.states.front().values;
    const std::vector<double>& sb = rb.states.front().values;
    ASSERT_EQ(sa.size(), sb.size());
    EXPECT_EQ(std::memcmp(sa.data(), sb.data(), sa.size() * sizeof(double)), 0);
    // and the episodes go on differently: two policies ran, not one twice
    EXPECT_NE(ra.actions, rb.actions);

    const json board = call(*station, "/api/leaderboard?scene=drawer");
    EXPECT_EQ(board["overall"]["comparisons"], round);
    ASSERT_EQ(board["overall"]["policies"].size(), 2u);
    const json& best = board["overall"]["policies"][0];
    EXPECT_EQ(best["policy"], "q-tra");
    EXPECT_EQ(best["wins"], round);
    EXPECT_GT(best["strength"].get<double>(), leader_strength);
    EXPECT_DOUBLE_EQ(best["mean_human_score"].get<double>(), 90);
    leader_strength = best["strength"];
  }
  const auto [status, markdown] = run_command(kStation + " leaderboard --recordings " + recordings.string());
  EXPECT_EQ(status, 0) << markdown;
  EXPECT_NE(markdown.find("## scene drawer (2 comparisons)"), std::string::npos) << markdown;
  EXPECT_NE(markdown.find("| q-tra |"), std::string::npos) << markdown;
}

}  // namespace
}  // namespace tra::station
