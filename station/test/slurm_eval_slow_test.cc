// Sharded evaluation on a real Slurm: a private single-node cluster on loopback
// (station/slurm/local-cluster.sh: Debian's munge, slurmctld and slurmd), a 3-shard job array
// of station/slurm/eval.sbatch and the merge job that waits for it (submit-eval.sh). The merged
// table is the unsharded run's, episode by episode, and a shard whose results are lost is rerun
// alone as an array of one task.

#include <gtest/gtest.h>

#include <chrono>
#include <filesystem>
#include <fstream>
#include <map>
#include <sstream>
#include <string>
#include <thread>

#include <nlohmann/json.hpp>

#include "base/station_process.h"
#include "eval/runner.h"
#include "net/ws_client.h"
#include "test/eval_rows.h"

namespace tra::station {
namespace {

namespace fs = std::filesystem;
using nlohmann::json;

const std::string kSlurm = TRA_SLURM_DIR;

// the cluster, stopped however the test ends
class LocalCluster {
 public:
  explicit LocalCluster(fs::path dir) : dir_(std::move(dir)) {
    const auto [status, output] = run_command(kSlurm + "/local-cluster.sh start " + dir_.string() + " 2");
    started_ = status == 0;
    output_ = output;
  }
  ~LocalCluster() { stop(); }
  void stop() {
    if (stopped_) return;
    run_command(kSlurm + "/local-cluster.sh stop " + dir_.string());
    stopped_ = true;
  }
  bool started() const { return started_; }
  const std::string& output() const { return output_; }
  // `command` with this cluster's configuration
  std::pair<int, std::string> run(const std::string& command) const {
    return run_command("SLURM_CONF=" + (dir_ / "slurm.conf").string() + " " + command);
  }
  std::string job_state(const std::string& job) const {
    const auto [status, output] = run("scontrol show job " + job + " | grep -o 'JobState=[A-Z_]*'");
    return output;
  }
  // waits up to `seconds` for `job` to finish (its output is complete only then); its state
  std::string wait_for_job(const std::string& job, int seconds) const {
    std::string state;
    for (int i = 0; i < 2 * seconds; ++i) {
      state = job_state(job);
      if (state.find("COMPLETED") != std::string::npos || state.find("FAILED") != std::string::npos ||
          state.find("CANCELLED") != std::string::npos || state.find("TIMEOUT") != std::string::npos) {
        return state;
      }
      std::this_thread::sleep_for(std::chrono::milliseconds(500));
    }
    return state;
  }
  std::string logs() const {
    std::string all;
    for (const char* log : {"slurmctld.log", "slurmd.log"}) {
      std::ifstream in(dir_ / "log" / log);
      std::stringstream text;
      text << in.rdbuf();
      const std::string t = text.str();
      all += std::string("--- ") + log + "\n" + (t.size() > 3000 ? t.substr(t.size() - 3000) : t);
    }
    return all;
  }

 private:
  fs::path dir_;
  bool started_ = false;
  bool stopped_ = false;
  std::string output_;
};

json read_json(const fs::path& path) {
  std::ifstream in(path);
  return json::parse(in);
}

std::string read_text(const fs::path& path) {
  std::ifstream in(path);
  std::stringstream text;
  text << in.rdbuf();
  return text.str();
}

// every shard's rows, by plan index
std::map<int, eval::EpisodeRow> shard_rows(const fs::path& out, int shards) {
  std::map<int, eval::EpisodeRow> rows;
  for (int i = 0; i < shards; ++i) {
    for (const auto& [index, row] : eval::read_rows(eval::RunFolder{out / ("shard-" + std::to_string(i))})) {
      rows[index] = row;
    }
  }
  return rows;
}

TEST(SlurmEvalTest, AThreeShardArrayAndItsMergeJobGiveTheUnshardedTableAndAShardRerunsAlone) {
  const fs::path root = fresh_dir("slurm-eval");
  LocalCluster cluster(root / "cluster");
  ASSERT_TRUE(cluster.started()) << cluster.output();

  const std::string station = STATION_BINARY;
  const std::string demos = (root / "demos").string(), checkpoint = (root / "tiny-tra.pt").string();
  const auto [demos_status, demos_output] = run_command(
      station + " demos --scene drawer --tasks training --episodes-per-task 2 --no-frames --out " + demos);
  ASSERT_EQ(demos_status, 0) << demos_output;
  const auto [train_status, train_output] = run_command(
      station + " train --method tra --data " + demos +
      " --steps 100 --batch 32 --warmup 0 --log-every 50 --threads 1 --out " + checkpoint);
  ASSERT_EQ(train_status, 0) << train_output;
  const std::string flags = "--suite drawer:open_drawer,drawer:close_drawer --seeds 1000-1002 --policy " +
                            checkpoint + " --video none";
  const fs::path unsharded = root / "unsharded";
  const auto [whole_status, whole_output] =
      run_command(station + " eval " + flags + " --workers 2 --out " + unsharded.string());
  ASSERT_EQ(whole_status, 0) << whole_output;

  const fs::path out = root / "sharded";
  const auto [submit_status, submit_output] = cluster.run(
      "STATION=" + station + " RUN_ID=slurmrun " + kSlurm + "/submit-eval.sh 3 " + out.string() + " " + flags);
  ASSERT_EQ(submit_status, 0) << submit_output;
  std::string array, merge;
  std::istringstream(submit_output) >> std::ws >> array >> array >> merge >> merge;
  ASSERT_FALSE(merge.empty()) << submit_output;
  ASSERT_NE(cluster.wait_for_job(merge, 300).find("COMPLETED"), std::string::npos)
      << "array " << array << ": " << cluster.job_state(array) << ", merge " << merge << ": "
      << cluster.job_state(merge) << "\n"
      << read_text(out / "slurm" / "merge.log") << read_text(out / "slurm" / "shard-0.log") << cluster.logs();
  EXPECT_NE(read_text(out / "slurm" / "merge.log").find("3 shards merged"), std::string::npos);

  const json merged = read_json(out / "merged" / "table.json"), whole = read_json(unsharded / "table.json");
  EXPECT_EQ(merged["tasks"], whole["tasks"]);
  EXPECT_EQ(merged["sets"], whole["sets"]);
  EXPECT_EQ(merged["episodes"], 12);
  const auto expected = eval::read_rows(eval::RunFolder{unsharded});
  expect_same_outcomes(shard_rows(out, 3), expected);

  // shard 1 loses its results, as a killed task leaves it: rerun alone, it resumes its own run
  for (const auto& entry : fs::directory_iterator(out / "shard-1" / "results")) fs::remove(entry.path());
  const fs::path rerun_table = out / "shard-1" / "table.md";
  fs::remove(rerun_table);
  const auto [rerun_status, rerun_output] =
      cluster.run("sbatch --parsable --array=1 --output=" + (out / "slurm" / "rerun-%a.log").string() + " " +
                  kSlurm + "/eval.sbatch " + station + " " + out.string() + " slurmrun 3 " + flags);
  ASSERT_EQ(rerun_status, 0) << rerun_output;
  std::string rerun_job = rerun_output;
  rerun_job.erase(rerun_job.find_last_not_of(" \n") + 1);
  ASSERT_NE(cluster.wait_for_job(rerun_job, 300).find("COMPLETED"), std::string::npos)
      << cluster.job_state(rerun_job) << read_text(out / "slurm" / "rerun-1.log") << cluster.logs();
  EXPECT_TRUE(fs::exists(rerun_table)) << "shard 1 was not finished again";
  EXPECT_NE(read_text(out / "slurm" / "rerun-1.log").find("(0 done)"), std::string::npos)
      << read_text(out / "slurm" / "rerun-1.log");
  expect_same_outcomes(shard_rows(out, 3), expected);
  const auto [merge_status, merge_output] =
      run_command(station + " eval merge " + (out / "shard-0").string() + " " + (out / "shard-1").string() +
                  " " + (out / "shard-2").string() + " --out " + (root / "merged-again").string());
  ASSERT_EQ(merge_status, 0) << merge_output;
  EXPECT_EQ(read_json(root / "merged-again" / "table.json")["tasks"], whole["tasks"]);
  cluster.stop();
  fs::remove_all(root);
}

TEST(SlurmEvalTest, AJobOfTheStationsQueueRunsOnSlurmAndGivesTheTableTheLocalRunGives) {
  const fs::path root = fresh_dir("slurm-queue");
  LocalCluster cluster(root / "cluster");
  ASSERT_TRUE(cluster.started()) << cluster.output();
  const std::string station = STATION_BINARY;
  const std::string demos = (root / "demos").string(), checkpoint = (root / "slurm-tra.pt").string();
  ASSERT_EQ(run_command(station + " demos --scene drawer --tasks training --episodes-per-task 2 --no-frames --out " +
                        demos).first, 0);
  ASSERT_EQ(run_command(station + " train --method tra --data " + demos +
                        " --steps 60 --batch 32 --warmup 0 --log-every 60 --threads 1 --out " + checkpoint).first, 0);
  const fs::path local = root / "local";
  const auto [local_status, local_output] = run_command(
      station + " eval --suite drawer:open_drawer,drawer:close_drawer --seeds 1000-1002 --conditioning language --policy " +
      checkpoint + " --workers 2 --out " + local.string());
  ASSERT_EQ(local_status, 0) << local_output;

  // the station finds the cluster as sbatch does, through SLURM_CONF
  ::setenv("SLURM_CONF", (root / "cluster" / "slurm.conf").c_str(), 1);
  const fs::path recordings = root / "store";
  StationProcess serve(station, {"--scene", "drawer", "--recordings", recordings.string(), "--stream-size", "160x120",
                                 "--policy", checkpoint, "--eval-slurm", kSlurm, "--eval-shards", "2"});
  ::unsetenv("SLURM_CONF");
  const json job = {{"suite", "drawer:open_drawer,drawer:close_drawer"}, {"policies", {"slurm-tra"}},
                    {"seeds", "1000-1002"}, {"conditioning", "language"}};
  const HttpResult submitted = http_request("127.0.0.1", serve.port(), "/api/jobs", "POST", job.dump(),
                                            {{"Content-Type", "application/json"}});
  ASSERT_EQ(submitted.status, 201) << submitted.body;
  const std::string id = json::parse(submitted.body)["id"];
  EXPECT_EQ(json::parse(submitted.body)["where"], "slurm");
  json state;
  for (int i = 0; i < 600; ++i) {
    state = json::parse(http_request("127.0.0.1", serve.port(), "/api/jobs/" + id).body);
    if (state["state"] == "completed" || state["state"] == "failed") break;
    std::this_thread::sleep_for(std::chrono::milliseconds(500));
  }
  ASSERT_EQ(state["state"], "completed") << state.dump() << cluster.logs();
  EXPECT_EQ(state["done"], 6);
  EXPECT_EQ(state["slurm_jobs"].size(), 2u);
  expect_same_outcomes(shard_rows(recordings / "jobs" / id / "run", 2), eval::read_rows(eval::RunFolder{local}));
  // the merged table is the run's table in the store, where the Episodes page's suite view reads it
  const json suite = json::parse(http_request("127.0.0.1", serve.port(), "/api/suites/" + id).body);
  EXPECT_EQ(suite["outcomes"].size(), 6u) << suite.dump();
  EXPECT_EQ(suite["tasks"], read_json(local / "table.json")["tasks"]);
  cluster.stop();
  std::error_code ignored;  // a daemon may still be writing its state as it stops
  fs::remove_all(root, ignored);
}

}  // namespace
}  // namespace tra::station
