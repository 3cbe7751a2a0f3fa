// `station eval` as a researcher runs it: a tiny checkpoint trained by the real binary, the suite
// run in worker processes, every episode recorded, the table written; the same outcomes from
// one worker as from two, from a resumed run as from an uninterrupted one; bad input refused.

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <map>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "base/station_process.h"
#include "eval/runner.h"
#include "net/ws_client.h"
#include "policy/checkpoint.h"
#include "policy/dataset.h"
#include "sim/episodes/episode_file.h"
#include "sim/render/image.h"
#include "store/index.h"
#include "test/decoded_video.h"
#include "test/eval_rows.h"

namespace tra::station {
namespace {

namespace fs = std::filesystem;
using nlohmann::json;

class EvalTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    dir_ = new fs::path(fresh_dir("eval"));
    const std::string station = STATION_BINARY;
    const std::string demos = (*dir_ / "demos").string();
    const auto [demos_status, demos_output] = run_command(
        station + " demos --scene drawer --tasks training --episodes-per-task 2 --no-frames --out " +
        demos);
    ASSERT_EQ(demos_status, 0) << demos_output;
    for (const char* method : {"tra", "lcbc"}) {
      const auto [status, output] = run_command(
          station + " train --method " + method + " --data " + demos +
          " --steps 100 --batch 32 --warmup 0 --log-every 50 --threads 1 --out " +
          (*dir_ / (std::string("tiny-") + method + ".pt")).string());
      ASSERT_EQ(status, 0) << output;
      // the log shows a dash for a term the method lacks (lcbc: both contrastive terms)
      EXPECT_EQ(output.find("nan"), std::string::npos) << output;
      EXPECT_EQ(output.find("nce -/-  acc -/-") != std::string::npos, method == std::string("lcbc"))
          << output;
    }
  }
  static void TearDownTestSuite() {
    fs::remove_all(*dir_);
    delete dir_;
  }

  // a pixels checkpoint (its frames the recorded 128 x 128) and goal pictures of 128 and 64
  // pixels, made by the tests that need them only
  static std::string pixels_checkpoint() {
    const fs::path checkpoint = *dir_ / "tiny-pixels.pt";
    if (fs::exists(checkpoint)) return checkpoint.string();
    const std::string station = STATION_BINARY;
    const std::string frames = (*dir_ / "frames").string();
    const auto [frames_status, frames_output] = run_command(
        station + " demos --scene drawer --tasks training --episodes-per-task 1 --cameras over_shoulder --out " +
        frames);
    EXPECT_EQ(frames_status, 0) << frames_output;
    const auto [pixels_status, pixels_output] = run_command(
        station + " train --method tra --mode pixels --image-size 16 --data " + frames +
        " --steps 10 --batch 8 --warmup 0 --log-every 10 --threads 1 --out " + checkpoint.string());
    EXPECT_EQ(pixels_status, 0) << pixels_output;
    for (const auto& [name, size] : {std::pair{"goal.png", "128x128"}, std::pair{"small.png", "64x64"}}) {
      const auto [status, output] = run_command(
          station + " render --scene drawer --camera over_shoulder --seed 7 --size " + size +
          " --out " + (*dir_ / name).string());
      EXPECT_EQ(status, 0) << output;
    }
    return checkpoint.string();
  }

  static std::string checkpoint(const char* name) { return (*dir_ / name).string(); }

  // `station eval` with these flags into dir_/out; its exit status and output
  static std::pair<int, std::string> eval(const std::string& out, const std::string& flags) {
    return run_command(std::string(STATION_BINARY) + " eval --out " + (*dir_ / out).string() +
                       " " + flags);
  }

  static json table(const std::string& out) {
    std::ifstream in(*dir_ / out / "table.json");
    return json::parse(in);
  }

  // by plan index: what each episode came to
  static std::map<int, eval::EpisodeRow> rows(const std::string& out) {
    return eval::read_rows(eval::RunFolder{*dir_ / out});
  }

  static fs::path* dir_;
};
fs::path* EvalTest::dir_ = nullptr;

const std::string kTwoTasks = "--suite drawer:open_drawer,drawer:close_drawer --seeds 1000-1002";

TEST_F(EvalTest, TrainingRunsOfTwoSeedsHoldOutTheEpisodesOfTheirHoldoutSeed) {
  const policy::Dataset demos = policy::Dataset::load({*dir_ / "demos"});
  const std::string split_4 = demos.split(0.5, 4).first.fingerprint();
  ASSERT_NE(split_4, demos.split(0.5, 2).first.fingerprint()) << "seeds 2 and 4 split alike";
  for (const char* seed : {"2", "4"}) {
    const fs::path checkpoint = *dir_ / (std::string("held-") + seed + ".pt");
    const auto [status, output] =
        run_command(std::string(STATION_BINARY) + " train --method lcbc --data " +
                    (*dir_ / "demos").string() + " --holdout 0.5 --holdout-seed 4 --seed " + seed +
                    " --steps 2 --batch 8 --warmup 0 --threads 1 --out " + checkpoint.string());
    ASSERT_EQ(status, 0) << output;
    // lcbc has no goal head: its held-out goal BC is a dash
    EXPECT_NE(output.find("held out: bc "), std::string::npos) << output;
    EXPECT_NE(output.find("/- (language/goal)"), std::string::npos) << output;
    EXPECT_EQ(output.find("nan"), std::string::npos) << output;
    EXPECT_EQ(policy::read_checkpoint_info(checkpoint).data_fingerprint, split_4)
        << "training seed " << seed;
  }
}

// policy-probe, here for the fixture's trained checkpoints: a training task's own instruction
// lies on its column, and words the policy never read are named
TEST_F(EvalTest, PolicyProbePlacesAnInstructionByTheTrainingInstructionsItIsNear) {
  const fs::path json_file = *dir_ / "probe.json";
  const auto [status, output] = run_command(
      std::string(STATION_BINARY) + " policy-probe --policy " + checkpoint("tiny-tra.pt") +
      " --instruction 'open the drawer' --instruction 'open the zzz drawer' --json " +
      json_file.string());
  ASSERT_EQ(status, 0) << output;
  EXPECT_NE(output.find("| \"open the zzz drawer\" | zzz |"), std::string::npos) << output;
  std::ifstream in(json_file);
  const json probe = json::parse(in);
  ASSERT_EQ(probe.at("probes").size(), 2u) << probe.dump();
  const json& own = probe["probes"][0];
  EXPECT_EQ(own.at("nearest"), "open_drawer") << own.dump();
  EXPECT_NEAR(own.at("cosine").at("open_drawer").get<double>(), 1.0, 1e-5) << own.dump();
  EXPECT_LT(own.at("cosine").at("close_drawer").get<double>(), 0.9999) << own.dump();
  EXPECT_TRUE(own.at("unknown_words").empty()) << own.dump();
  EXPECT_EQ(probe["probes"][1].at("unknown_words"), json::array({"zzz"}));

  const auto [none_status, none_output] = run_command(
      std::string(STATION_BINARY) + " policy-probe --policy " + checkpoint("tiny-tra.pt"));
  EXPECT_EQ(none_status, 2) << none_output;
  EXPECT_NE(none_output.find("scene 'drawer' has no multi-step task"), std::string::npos)
      << none_output;

  const auto [both_status, both_output] =
      run_command(std::string(STATION_BINARY) + " policy-probe --policy " +
                  checkpoint("tiny-tra.pt") + " --instruction 'open the drawer' --paraphrases");
  EXPECT_EQ(both_status, 2) << both_output;
  EXPECT_NE(both_output.find("--paraphrases probes the scene's multi-step tasks"),
            std::string::npos)
      << both_output;
}

TEST_F(EvalTest, TwoWorkersGiveTheOutcomesOfOneAndRecordEveryEpisode) {
  const std::string flags = kTwoTasks + " --policy " + checkpoint("tiny-tra.pt") + " --policy " +
                            checkpoint("tiny-lcbc.pt") + " --video none";
  const auto [one_status, one_output] = eval("one", flags + " --workers 1");
  ASSERT_EQ(one_status, 0) << one_output;
  const auto [two_status, two_output] = eval("two", flags + " --workers 2");
  ASSERT_EQ(two_status, 0) << two_output;
  // 2 tasks x 3 seeds: tra with language and goals, lcbc with language
  const auto one = rows("one"), two = rows("two");
  ASSERT_EQ(one.size(), 18u);
  ASSERT_EQ(two.size(), 18u);
  expect_same_outcomes(two, one);
  // both workers took part
  EXPECT_TRUE(fs::exists(*dir_ / "two" / "results" / "worker-0.jsonl"));
  EXPECT_TRUE(fs::exists(*dir_ / "two" / "results" / "worker-1.jsonl"));

  // every episode is on disk as the station records policy episodes
  int language = 0, goal = 0;
  for (const auto& [index, row] : two) {
    const sim::EpisodeSummary s =
        sim::read_episode_summary(*dir_ / "two" / "episodes" / (row.episode_id + ".h5"));
    EXPECT_EQ(s.kind, "eval");
    EXPECT_TRUE(s.driver == "policy:tiny-tra" || s.driver == "policy:tiny-lcbc") << s.driver;
    EXPECT_EQ(s.checkpoint, s.driver.substr(7));
    EXPECT_EQ(s.steps, row.steps);
    EXPECT_EQ(s.progress.success, row.success);
    language += s.conditioning == "language" ? 1 : 0;
    goal += s.conditioning == "goal" ? 1 : 0;
    EXPECT_TRUE(s.cameras.empty()) << "--video none records no frames";
  }
  EXPECT_EQ(language, 12);
  EXPECT_EQ(goal, 6);

  // the table counts them: tra and lcbc on set A, tra tested against lcbc
  const json t = table("two");
  EXPECT_EQ(t["methods"], json({"tra", "lcbc"}));
  ASSERT_EQ(t["tasks"].size(), 6u);  // 2 tasks x (tra, lcbc language; tra goal)
  int counted = 0;
  for (const json& cell : t["tasks"]) counted += cell["episodes"].get<int>();
  EXPECT_EQ(counted, 18);
  ASSERT_EQ(t["comparisons"].size(), 1u);
  EXPECT_EQ(t["comparisons"][0]["baseline"], "lcbc");
  EXPECT_EQ(t["comparisons"][0]["conditioning"], "language");
  EXPECT_TRUE(fs::exists(*dir_ / "two" / "table.md"));
  EXPECT_TRUE(fs::exists(*dir_ / "two" / "chart.svg"));
  EXPECT_NE(two_output.find("| A one-step / open_drawer |"), std::string::npos) << two_output;
}

TEST_F(EvalTest, AResumedRunGivesTheTableOfAnUninterruptedOne) {
  const std::string flags =
      kTwoTasks + " --policy " + checkpoint("tiny-tra.pt") + " --video none --workers 2";
  const auto [whole_status, whole_output] = eval("whole", flags);
  ASSERT_EQ(whole_status, 0) << whole_output;
  const auto [cut_status, cut_output] = eval("cut", flags);
  ASSERT_EQ(cut_status, 0) << cut_output;
  // interrupt it after the fact: keep worker 0's first two rows and half of its third line, as
  // a worker killed mid-write leaves them, and drop worker 1's rows altogether
  const fs::path results = *dir_ / "cut" / "results";
  std::vector<std::string> lines;
  {
    std::ifstream in(results / "worker-0.jsonl");
    for (std::string line; std::getline(in, line);) lines.push_back(line);
  }
  ASSERT_GE(lines.size(), 3u);
  {
    std::ofstream out(results / "worker-0.jsonl", std::ios::trunc);
    out << lines[0] << "\n" << lines[1] << "\n" << lines[2].substr(0, lines[2].size() / 2);
  }
  fs::remove(results / "worker-1.jsonl");
  fs::remove(*dir_ / "cut" / "table.json");
  EXPECT_EQ(rows("cut").size(), 2u);

  const auto [resume_status, resume_output] = eval("cut", "--resume --workers 2 --video none");
  ASSERT_EQ(resume_status, 0) << resume_output;
  EXPECT_NE(resume_output.find("(2 done)"), std::string::npos) << resume_output;
  const json whole = table("whole"), resumed = table("cut");
  EXPECT_EQ(resumed["tasks"], whole["tasks"]);
  EXPECT_EQ(resumed["sets"], whole["sets"]);
  EXPECT_EQ(resumed["episodes"], 12);

  // a run is only resumed as it was asked for, and never overwritten
  const auto [again_status, again_output] = eval("cut", flags);
  EXPECT_NE(again_status, 0);
  EXPECT_NE(again_output.find("holds a run already: --resume goes on with it"), std::string::npos)
      << again_output;
  const auto [store_status, store_output] = eval("cut", "--resume --recordings elsewhere");
  EXPECT_NE(store_status, 0);
  EXPECT_NE(store_output.find("drop --recordings"), std::string::npos) << store_output;
  const auto [changed_status, changed_output] = eval("cut", "--resume --seeds 1000-1009");
  EXPECT_NE(changed_status, 0);
  EXPECT_NE(changed_output.find("--resume goes on with the run's own request; drop --seeds"),
            std::string::npos)
      << changed_output;
}

TEST_F(EvalTest, RunsOfOneCheckpointEachCombineIntoTheTableOfOneRunOfBoth) {
  const std::string flags = kTwoTasks + " --video none --workers 2 --policy ";
  for (const auto& [out, policies] :
       {std::pair{"tra-only", checkpoint("tiny-tra.pt")}, std::pair{"lcbc-only", checkpoint("tiny-lcbc.pt")},
        std::pair{"both", checkpoint("tiny-tra.pt") + " --policy " + checkpoint("tiny-lcbc.pt")}}) {
    const auto [status, output] = eval(out, flags + policies);
    ASSERT_EQ(status, 0) << output;
  }
  const std::string station = STATION_BINARY;
  const auto combine = [&](const std::string& runs) {
    return run_command(station + " eval-table " + runs + " --out " + (*dir_ / "combined").string());
  };
  const std::string tra_only = (*dir_ / "tra-only").string(), lcbc_only = (*dir_ / "lcbc-only").string();
  const auto [status, output] = combine("--run " + tra_only + " --run " + lcbc_only);
  ASSERT_EQ(status, 0) << output;
  const json combined = table("combined"), both = table("both");
  EXPECT_EQ(combined["methods"], both["methods"]);
  EXPECT_EQ(combined["tasks"], both["tasks"]);
  EXPECT_EQ(combined["sets"], both["sets"]);
  EXPECT_EQ(combined["comparisons"], both["comparisons"]);
  EXPECT_EQ(combined["episodes"], 18);
  EXPECT_EQ(combined["runs"].size(), 2u);
  EXPECT_TRUE(fs::exists(*dir_ / "combined" / "chart.svg"));
  EXPECT_NE(output.find("12 of 12 episodes"), std::string::npos) << output;
  for (const json& o : combined["outcomes"]) {
    EXPECT_FALSE(o.value("sub_goals_met", json::array()).empty()) << "each run's store gives its sub-goals: " << o.dump();
  }

  // a run copied without its episodes still counts, without the sub-goals
  const fs::path bare = *dir_ / "tra-bare";
  fs::create_directories(bare);
  fs::copy(*dir_ / "tra-only" / "run.json", bare / "run.json");
  fs::copy(*dir_ / "tra-only" / "results", bare / "results");
  const auto [bare_run_status, bare_run_output] = combine("--run " + bare.string() + " --run " + lcbc_only);
  ASSERT_EQ(bare_run_status, 0) << bare_run_output;
  EXPECT_NE(bare_run_output.find("no episode store"), std::string::npos) << bare_run_output;
  EXPECT_EQ(table("combined")["tasks"], both["tasks"]);

  // an episode counted twice, or a folder that holds no run, is refused naming it
  const auto [twice_status, twice_output] = combine("--run " + tra_only + " --run " + tra_only);
  EXPECT_NE(twice_status, 0);
  EXPECT_NE(twice_output.find("counts each episode once"), std::string::npos) << twice_output;
  const auto [none_status, none_output] = combine("--run " + (*dir_ / "nowhere").string());
  EXPECT_NE(none_status, 0);
  EXPECT_NE(none_output.find("nowhere/run.json' does not exist"), std::string::npos) << none_output;
  const auto [bare_status, bare_output] = combine("");
  EXPECT_NE(bare_status, 0);
  EXPECT_NE(bare_output.find("--run DIR"), std::string::npos) << bare_output;
}

TEST_F(EvalTest, ThreeShardsMergeIntoTheTableOfTheUnshardedRunEpisodeByEpisode) {
  const std::string flags = kTwoTasks + " --policy " + checkpoint("tiny-tra.pt") + " --policy " +
                            checkpoint("tiny-lcbc.pt") + " --video none --workers 2";
  const auto [whole_status, whole_output] = eval("unsharded", flags);
  ASSERT_EQ(whole_status, 0) << whole_output;
  std::string shard_dirs;
  for (int i = 0; i < 3; ++i) {
    const std::string out = "shard-" + std::to_string(i);
    const auto [status, output] = eval(out, flags + " --shard " + std::to_string(i) + "/3 --run-id sharded");
    ASSERT_EQ(status, 0) << output;
    // 6 groups of a task and seed, 2 a shard, each of 3 episodes (tra twice, lcbc once)
    EXPECT_NE(output.find("6 episodes (shard " + std::to_string(i) + "/3 of 18)"), std::string::npos) << output;
    EXPECT_EQ(rows(out).size(), 6u);
    shard_dirs += " " + (*dir_ / out).string();
  }
  const std::string station = STATION_BINARY;
  const auto merge = [&](const std::string& dirs) {
    return run_command(station + " eval merge" + dirs + " --out " + (*dir_ / "merged").string());
  };

  // a shard killed part-way is refused until it is resumed alone
  const fs::path killed = *dir_ / "shard-1" / "results";
  for (const auto& entry : fs::directory_iterator(killed)) fs::remove(entry.path());
  const auto [cut_status, cut_output] = merge(shard_dirs);
  EXPECT_NE(cut_status, 0);
  EXPECT_NE(cut_output.find("(shard 1/3) has 0 of its 6 episodes: `station eval --out "), std::string::npos)
      << cut_output;
  const auto [resume_status, resume_output] = eval("shard-1", "--resume --workers 2 --video none");
  ASSERT_EQ(resume_status, 0) << resume_output;

  const auto [status, output] = merge(shard_dirs);
  ASSERT_EQ(status, 0) << output;
  EXPECT_NE(output.find("3 shards merged"), std::string::npos) << output;
  const json merged = table("merged"), whole = table("unsharded");
  EXPECT_EQ(merged["tasks"], whole["tasks"]);
  EXPECT_EQ(merged["sets"], whole["sets"]);
  EXPECT_EQ(merged["comparisons"], whole["comparisons"]);
  EXPECT_EQ(merged["episodes"], 18);
  // episode by episode: every plan index once, with the unsharded run's outcome
  const auto unsharded = rows("unsharded");
  std::map<int, eval::EpisodeRow> sharded;
  for (int i = 0; i < 3; ++i) {
    for (const auto& [index, row] : rows("shard-" + std::to_string(i))) {
      EXPECT_TRUE(sharded.emplace(index, row).second) << "episode " << index << " ran in two shards";
    }
  }
  expect_same_outcomes(sharded, unsharded);
  for (const auto& [index, row] : sharded) {
    EXPECT_EQ(row.episode_id.rfind("sharded-", 0), 0u) << row.episode_id;
  }

  // what is not one whole run is refused, naming what is wrong
  const std::string s0 = " " + (*dir_ / "shard-0").string(), s1 = " " + (*dir_ / "shard-1").string();
  const auto [other_status, other_output] =
      eval("other-shard", "--suite drawer:open_drawer,drawer:close_drawer --seeds 1000-1003 --policy " +
                              checkpoint("tiny-tra.pt") + " --video none --shard 2/3");
  ASSERT_EQ(other_status, 0) << other_output;
  for (const auto& [dirs, expected] : std::vector<std::pair<std::string, std::string>>{
           {s0 + s1, "shard 2/3 is missing (given: 0, 1)"},
           {s0 + s0, "are the same shard"},
           {s0 + s1 + " " + (*dir_ / "other-shard").string(), "its request differs in checkpoints, seeds"},
           {s0 + " " + (*dir_ / "nowhere").string(), "nowhere/run.json' does not exist"},
           {"", "name the shards' run folders"},
       }) {
    const auto [bad_status, bad_output] = merge(dirs);
    EXPECT_NE(bad_status, 0) << dirs;
    EXPECT_NE(bad_output.find(expected), std::string::npos) << dirs << "\n" << bad_output;
  }
  for (const auto& [shard_flags, expected] : std::vector<std::pair<std::string, std::string>>{
           {flags + " --shard 3/3", "--shard: expected I/N with 0 <= I < N"},
           {flags + " --shard 1", "--shard: expected I/N"},
           {flags + " --shard 7/8", "the plan has 6 groups of a task and seed, so this shard would run nothing"},
           {flags + " --run-id ../up", "--run-id: expected 1 to 64 letters"},
           {"--resume --shard 0/2", "drop --shard"},
       }) {
    const auto [bad_status, bad_output] = eval(shard_flags.find("--resume") == 0 ? "shard-0" : "bad-shard", shard_flags);
    EXPECT_NE(bad_status, 0) << shard_flags;
    EXPECT_NE(bad_output.find(expected), std::string::npos) << shard_flags << "\n" << bad_output;
  }
}

TEST_F(EvalTest, AGoalEpisodeRecordsItsGoalImageAndBothCameras) {
  const auto [status, output] = eval(
      "video", "--suite drawer:close_drawer --seeds 1000-1000 --conditioning goal --workers 1 "
               "--policy " + checkpoint("tiny-tra.pt"));
  ASSERT_EQ(status, 0) << output;
  const auto r = rows("video");
  ASSERT_EQ(r.size(), 1u);
  const sim::EpisodeSummary s =
      sim::read_episode_summary(*dir_ / "video" / "episodes" / (r.begin()->second.episode_id + ".h5"));
  EXPECT_EQ(s.conditioning, "goal");
  EXPECT_TRUE(s.has_goal_image);
  EXPECT_EQ(s.cameras, (std::vector<std::string>{"over_shoulder", "wrist"}));
  EXPECT_EQ(s.frame_width, 128);
  EXPECT_TRUE(r.begin()->second.goal_met) << "the expert closes the drawer from seed 1000";
}

TEST_F(EvalTest, UnderBulletEveryEpisodeAndItsGoalAreSimulatedByBulletAndReplayAsRecorded) {
  const auto [status, output] = eval(
      "bullet", "--suite drawer:close_drawer --seeds 1000-1000 --conditioning goal --workers 1 --video none "
                "--physics bullet --policy " + checkpoint("tiny-tra.pt"));
  ASSERT_EQ(status, 0) << output;
  EXPECT_NE(output.find("- physics: bullet"), std::string::npos) << "the table says so: " << output;
  const auto r = rows("bullet");
  ASSERT_EQ(r.size(), 1u);
  const fs::path file = *dir_ / "bullet" / "episodes" / (r.begin()->second.episode_id + ".h5");
  EXPECT_EQ(sim::read_episode_summary(file).physics, "bullet");
  EXPECT_TRUE(r.begin()->second.goal_met) << "the Bullet expert closes the drawer from seed 1000";
  const auto [replay_status, replay_output] =
      run_command(std::string(STATION_BINARY) + " replay " + file.string());
  EXPECT_EQ(replay_status, 0) << replay_output;
  EXPECT_NE(replay_output.find("states match"), std::string::npos) << replay_output;
  // a resumed run keeps its engine
  const auto [resumed, resumed_output] = eval("bullet", "--resume --physics mujoco");
  EXPECT_EQ(resumed, 2) << resumed_output;
  EXPECT_NE(resumed_output.find("drop --physics"), std::string::npos) << resumed_output;
}

TEST_F(EvalTest, HqVideoIsRenderedFromTheSubstepsAndTheStoreServesTheRun) {
  const auto [status, output] = eval(
      "hq", "--suite drawer:close_drawer --seeds 1000-1000 --conditioning language --workers 1 "
            "--video hq --policy " + checkpoint("tiny-tra.pt"));
  ASSERT_EQ(status, 0) << output;
  const auto r = rows("hq");
  ASSERT_EQ(r.size(), 1u);
  const eval::EpisodeRow& row = r.begin()->second;
  const fs::path store = *dir_ / "hq" / "episodes";

  // three frames a control step (15 fps at 5 Hz) and one of the start, 320 x 240
  const DecodedVideo video = decode_video(store / (row.episode_id + ".mp4"));
  EXPECT_EQ(video.width, 320);
  EXPECT_EQ(video.height, 240);
  EXPECT_TRUE(video.same_size);
  EXPECT_EQ(video.frames, 1 + 3 * row.steps) << row.steps << " steps";
  EXPECT_NEAR(video.fps, 15.0, 0.01);

  std::ifstream run_json(*dir_ / "hq" / "run.json");
  const std::string run_id = json::parse(run_json)["request"]["run_id"];
  const sim::EpisodeSummary s = sim::read_episode_summary(store / (row.episode_id + ".h5"));
  EXPECT_EQ(s.suite_run, run_id);
  EXPECT_EQ(s.frame_width, 128) << "the policy's frames are recorded as with --video policy";
  {
    EpisodeIndex index(store);
    EpisodeFilter by_run;
    by_run.suite_run = run_id;
    EXPECT_EQ(index.list(by_run).size(), 1u) << "eval indexes the store it recorded into";
  }
  std::ifstream kept(eval::suite_table_path(store, run_id));
  ASSERT_TRUE(kept) << "the store keeps the run's table";
  const json table = json::parse(kept);
  ASSERT_EQ(table["outcomes"].size(), 1u);
  EXPECT_EQ(table["outcomes"][0]["episode_id"], row.episode_id);
  // each outcome carries its sub-goals as the episode ended, from the store's index
  const json& met = table["outcomes"][0]["sub_goals_met"];
  ASSERT_EQ(met.size(), s.progress.sub_goals.size()) << table["outcomes"][0].dump();
  ASSERT_FALSE(met.empty());
  for (std::size_t i = 0; i < met.size(); ++i) {
    EXPECT_EQ(met[i]["description"], s.progress.sub_goals[i].description);
    EXPECT_EQ(met[i]["met"], s.progress.sub_goals[i].met);
    EXPECT_EQ(met[i]["out_of_order"], sim::done_out_of_order(s.progress.sub_goals[i]));
  }

  // the Episodes page's suite view reads the run from the store
  StationProcess station(STATION_BINARY, {"--recordings", store.string()});
  const auto get = [&](const std::string& target) {
    return http_request("127.0.0.1", station.port(), target);
  };
  const HttpResult runs = get("/api/suites");
  ASSERT_EQ(runs.status, 200) << runs.body;
  const json listed = json::parse(runs.body)["runs"];
  ASSERT_EQ(listed.size(), 1u) << runs.body;
  EXPECT_EQ(listed[0]["run_id"], run_id);
  EXPECT_EQ(listed[0]["episodes"], 1);
  const HttpResult one = get("/api/suites/" + run_id);
  ASSERT_EQ(one.status, 200) << one.body;
  EXPECT_EQ(json::parse(one.body)["outcomes"][0]["episode_id"], row.episode_id);
  const HttpResult chart = get("/api/suites/" + run_id + "/chart.svg");
  EXPECT_EQ(chart.status, 200);
  EXPECT_EQ(chart.content_type, "image/svg+xml");
  EXPECT_EQ(chart.body.rfind("<svg", 0), 0u);
  const HttpResult episodes = get("/api/episodes?suite_run=" + run_id);
  EXPECT_EQ(json::parse(episodes.body)["count"], 1) << episodes.body;
  EXPECT_EQ(json::parse(episodes.body)["episodes"][0]["suite_run"], run_id);
  EXPECT_EQ(get("/api/suites/not..an..id").status, 400);
  const HttpResult missing = get("/api/suites/eval19990101T000000");
  EXPECT_EQ(missing.status, 404);
  EXPECT_NE(missing.body.find("no run 'eval19990101T000000'"), std::string::npos) << missing.body;
}

TEST_F(EvalTest, AResearchersGoalImageConditionsAPixelsPolicyAndIsRecorded) {
  std::ofstream(*dir_ / "goals.tsv") << "# task\tgoal image, relative to this file\nclose_drawer\tgoal.png\n";
  const std::string flags = "--suite drawer:close_drawer --seeds 1000-1000 --conditioning goal "
                            "--workers 1 --policy " + pixels_checkpoint();
  const auto [status, output] =
      eval("goal-image", flags + " --goal-images " + (*dir_ / "goals.tsv").string());
  ASSERT_EQ(status, 0) << output;
  EXPECT_NE(output.find("- goals: " + (*dir_ / "goals.tsv").string()), std::string::npos) << output;
  const auto [expert_status, expert_output] = eval("expert-goal", flags);
  ASSERT_EQ(expert_status, 0) << expert_output;

  const auto record_of = [&](const std::string& out) {
    const auto r = rows(out);
    EXPECT_EQ(r.size(), 1u);
    return sim::read_episode_file(*dir_ / out / "episodes" / (r.begin()->second.episode_id + ".h5"));
  };
  const sim::EpisodeRecord mine = record_of("goal-image");
  const sim::EpisodeRecord expert = record_of("expert-goal");
  const sim::Image picture = sim::read_png((*dir_ / "goal.png").string());
  ASSERT_TRUE(mine.goal_image.has_value());
  EXPECT_EQ(mine.goal_image->rgb, picture.rgb) << "the episode records the goal it was shown";
  ASSERT_TRUE(expert.goal_image.has_value());
  EXPECT_NE(expert.goal_image->rgb, picture.rgb);
  EXPECT_NE(mine.actions.front(), expert.actions.front()) << "another goal, another first action";
}

TEST_F(EvalTest, BadInputIsRefusedWithWhatWasWrong) {
  const std::string tra = " --policy " + checkpoint("tiny-tra.pt");
  std::vector<std::pair<std::string, std::string>> cases = {
      {"--suite everything" + tra, "--suite 'everything': no such suite or task"},
      {"--suite drawer:fly" + tra, "unknown task 'fly'"},
      {"--suite open_drawer" + tra, "several scenes have this task; name one (dependency:open_drawer, drawer:open_drawer)"},
      {"--suite semantic_generalization:put_corn_in_bowl" + tra,
       "trained on scene 'drawer', and no task of the suite is in it"},
      {"--suite one-step --mode pixels" + tra, "a state checkpoint, and --mode is pixels"},
      {"--suite one-step --conditioning goal --policy " + checkpoint("tiny-lcbc.pt"),
       "(lcbc) does not take goal conditioning"},
      {"--suite one-step --workers 0" + tra, "--workers"},
      {"--suite one-step --instructions " + (*dir_ / "none.tsv").string() + tra, "none.tsv': cannot read it"},
      {"--suite one-step --seeds 9-3" + tra, "--seeds: expected a range A-B"},
      {"--suite one-step --seeds 1000-1004 --episodes-per-task 3" + tra, "disagree"},
      {"--suite one-step --policy " + (*dir_ / "missing.pt").string(), "missing.pt"},
      {"--suite one-step", "--policy: name at least one checkpoint"},
      {"--suite one-step --video 4k" + tra, "--video: expected policy, hq or none, got '4k'"},
      {"--suite one-step --recordings /proc/no-store" + tra, "episode store '/proc/no-store'"},
  };
  std::ofstream(*dir_ / "missing.tsv") << "close_drawer\tnowhere.png\n";
  std::ofstream(*dir_ / "small.tsv") << "close_drawer\tsmall.png\n";
  std::ofstream(*dir_ / "right.tsv") << "close_drawer\tgoal.png\n";
  const std::string pixels = " --suite drawer:close_drawer --policy " + pixels_checkpoint();
  cases.insert(cases.end(), {
      {pixels + " --goal-images " + (*dir_ / "none.tsv").string(), "none.tsv': cannot read it"},
      {pixels + " --goal-images " + (*dir_ / "missing.tsv").string(),
       "goal image '" + (*dir_ / "nowhere.png").string() + "' does not exist"},
      {pixels + " --goal-images " + (*dir_ / "small.tsv").string(),
       "is 64x64, and policy 'tiny-pixels' sees 128x128 over_shoulder frames"},
      {" --suite drawer:close_drawer" + tra + " --goal-images " + (*dir_ / "right.tsv").string(),
       "checkpoint 'tiny-tra' sees the state; goal images condition pixels policies only"},
      {" --suite drawer:close_drawer --remote-policy grpc://x", "--remote-policy"},
      {" --suite drawer:close_drawer --remote-policy octo:http://127.0.0.1:9 --mode state",
       "a remote policy sees pixels, and --mode is state"},
      {" --suite drawer:close_drawer" + tra + " --remote-policy octo:http://127.0.0.1:9,name=tiny-tra",
       "a policy named 'tiny-tra' is evaluated already: give it another with ,name=N"},
  });
  for (const auto& [flags, expected] : cases) {
    const auto [status, output] = eval("bad", flags);
    EXPECT_NE(status, 0) << flags;
    EXPECT_NE(output.find(expected), std::string::npos) << flags << "\n" << output;
  }
  // an instructions file that names a task the suite does not have
  std::ofstream(*dir_ / "bad.tsv") << "open_drawer\tpull it open\nfly\tfly away\n";
  const auto [status, output] =
      eval("bad", "--suite one-step --instructions " + (*dir_ / "bad.tsv").string() + tra);
  EXPECT_NE(status, 0);
  EXPECT_NE(output.find("line 2: the suite has no task 'fly'"), std::string::npos) << output;
  EXPECT_FALSE(fs::exists(*dir_ / "bad" / "run.json")) << "a refused run leaves nothing behind";
}

}  // namespace
}  // namespace tra::station
