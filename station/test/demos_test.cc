#include "cli/demos.h"

#include <gtest/gtest.h>
#include <unistd.h>

#include <cmath>
#include <cstdio>
#include <map>
#include <set>
#include <utility>

#include "sim/tasks/expert.h"
#include "sim/tasks/staged_start.h"
#include "sim/tasks/task.h"
#include "store/expert_recording.h"

namespace tra::station {
namespace {

namespace fs = std::filesystem;

template <typename F>
std::string invalid_argument_of(F&& f) {
  try {
    f();
  } catch (const std::invalid_argument& e) {
    return e.what();
  }
  return "(no invalid_argument)";
}

std::vector<std::string> ids_of(const std::vector<sim::Task>& tasks) {
  std::vector<std::string> ids;
  for (const auto& t : tasks) ids.push_back(t.id);
  return ids;
}

// state-only recording options, as `station demos --no-frames` uses
ExpertRecordingOptions state_only(double noise_m) {
  ExpertRecordingOptions options;
  options.cameras.clear();
  options.kind = "demo";
  options.translation_noise_m = noise_m;
  return options;
}

TEST(DemoTasks, TrainingSelectsEverySingleStepTaskOfTheSceneInOrder) {
  const sim::Scene drawer = sim::load_scene("drawer");
  EXPECT_EQ(ids_of(select_demo_tasks(drawer, std::nullopt, "training")),
            (std::vector<std::string>{"open_drawer", "put_mushroom_in_drawer", "close_drawer"}));
  const sim::Scene semantic = sim::load_scene("semantic_generalization");
  const auto training = select_demo_tasks(semantic, std::nullopt, "training");
  EXPECT_EQ(training.size(), 8u);
  for (const auto& t : training) EXPECT_FALSE(t.compositional) << t.id;
  EXPECT_EQ(ids_of(select_demo_tasks(drawer, std::nullopt, "close_drawer,open_drawer")),
            (std::vector<std::string>{"close_drawer", "open_drawer"}));
  EXPECT_EQ(ids_of(select_demo_tasks(drawer, "open_drawer", std::nullopt)),
            (std::vector<std::string>{"open_drawer"}));
}

TEST(DemoTasks, ACeilingRunMayNameCompositionalTasksButTrainingNeverTakesThem) {
  const sim::Scene semantic = sim::load_scene("semantic_generalization");
  EXPECT_EQ(ids_of(select_demo_tasks(semantic, "food_in_bowl", std::nullopt, true)),
            (std::vector<std::string>{"food_in_bowl"}));
  for (const auto& t : select_demo_tasks(semantic, std::nullopt, "training", true)) {
    EXPECT_FALSE(t.compositional) << t.id;
  }
}

TEST(DemoTasks, RefusesCompositionalUnknownRepeatedAndAmbiguousSelections) {
  const sim::Scene semantic = sim::load_scene("semantic_generalization");
  EXPECT_EQ(invalid_argument_of([&] { select_demo_tasks(semantic, "food_in_bowl", std::nullopt); }),
            "--task: task 'food_in_bowl' is compositional: compositional tasks never enter a "
            "training set");
  EXPECT_NE(invalid_argument_of([&] {
              select_demo_tasks(semantic, std::nullopt, "put_corn_in_bowl,everything_in_bowl");
            }).find("--tasks: task 'everything_in_bowl' is compositional"),
            std::string::npos);
  const sim::Scene drawer = sim::load_scene("drawer");
  EXPECT_NE(invalid_argument_of([&] {
              select_demo_tasks(drawer, std::nullopt, "open_drawer,fly");
            }).find("--tasks: scene 'drawer': unknown task 'fly'"),
            std::string::npos);
  EXPECT_NE(invalid_argument_of([&] {
              select_demo_tasks(drawer, std::nullopt, "open_drawer,");
            }).find("--tasks: expected 'training' or ids"),
            std::string::npos);
  EXPECT_EQ(invalid_argument_of(
                [&] { select_demo_tasks(drawer, std::nullopt, "open_drawer,open_drawer"); }),
            "--tasks: task 'open_drawer' is listed twice");
  EXPECT_NE(invalid_argument_of([&] {
              select_demo_tasks(drawer, "open_drawer", "training");
            }).find("--task and --tasks"),
            std::string::npos);
  EXPECT_NE(invalid_argument_of([&] {
              select_demo_tasks(drawer, std::nullopt, std::nullopt);
            }).find("is required"),
            std::string::npos);
}

TEST(DemoNoiseFlag, TakesMetresAndNamesTheFlagForAnythingElse) {
  EXPECT_DOUBLE_EQ(parse_noise_flag("0.005"), 0.005);
  EXPECT_DOUBLE_EQ(parse_noise_flag("0"), 0.0);
  for (const std::string bad : {"abc", "-1", "nan", "inf", "", "0.01m"}) {
    EXPECT_NE(invalid_argument_of([&] { parse_noise_flag(bad); }).find("--noise: "),
              std::string::npos)
        << bad;
  }
}

TEST(DemoProgress, ReportsDoneSuccessRateSpeedAndTimeLeft) {
  EXPECT_EQ(DemoProgress::line(5, 10, 4, 2.0),
            "demos 5/10 [##########..........] 80% successful, 2.50 episodes/s, ETA 0:02");
  EXPECT_EQ(DemoProgress::line(0, 10, 0, 0.0),
            "demos 0/10 [....................] --% successful, -- episodes/s, ETA --");
  EXPECT_NE(DemoProgress::line(1, 7201, 1, 1.0).find("ETA 2:00:00"), std::string::npos);
  // a resumed run: 4 of the 5 done were there before it began, so 1 episode in 2 s
  EXPECT_EQ(DemoProgress::line(5, 10, 4, 2.0, 4),
            "demos 5/10 [##########..........] 80% successful, 0.50 episodes/s, ETA 0:10");
}

TEST(DemoProgress, PrintsALinePerTwentiethWhenNotOnATerminal) {
  std::FILE* out = std::tmpfile();
  ASSERT_NE(out, nullptr);
  DemoProgress progress(out, 40, /*in_place=*/false);
  for (int done = 1; done <= 40; ++done) progress.update(done, done);
  progress.finish();
  std::rewind(out);
  int lines = 0, bars = 0;
  char buffer[512];
  while (std::fgets(buffer, sizeof buffer, out)) {
    ++lines;
    bars += std::string(buffer).rfind("demos ", 0) == 0 &&
            std::string(buffer).find('[') != std::string::npos;
  }
  std::fclose(out);
  EXPECT_EQ(bars, 20);
  EXPECT_EQ(lines, 21);  // and the closing totals
}

TEST(ExpertRecording, NoiseMovesTheStatesButRecordsTheExpertsOwnActions) {
  const sim::Scene scene = sim::load_scene("drawer");
  const sim::Task task = sim::find_task(scene, "open_drawer");
  sim::World world(scene);
  constexpr std::uint64_t kSeed = 3;
  const sim::EpisodeRecord clean =
      record_expert_episode(world, nullptr, task, kSeed, state_only(0));
  const sim::EpisodeRecord noisy =
      record_expert_episode(world, nullptr, task, kSeed, state_only(0.01));
  const sim::EpisodeRecord again =
      record_expert_episode(world, nullptr, task, kSeed, state_only(0.01));

  const sim::EpisodeSummary& s = noisy.summary;
  EXPECT_EQ(s.kind, "demo");
  EXPECT_EQ(s.driver, "expert");
  EXPECT_TRUE(s.cameras.empty());
  EXPECT_EQ(s.frame_width, 0);
  EXPECT_TRUE(noisy.frames.empty());
  EXPECT_EQ(s.start.action_noise_m, 0.01) << "the record says how its states were perturbed";
  EXPECT_EQ(clean.summary.start, sim::EpisodeSummary::Start{});
  ASSERT_EQ(noisy.actions.size(), static_cast<std::size_t>(s.steps));
  ASSERT_EQ(noisy.states.size(), noisy.actions.size() + 1);
  EXPECT_NO_THROW(sim::validate_episode_record(noisy));

  // the same start, then another trajectory; the same seed gives the same noise
  EXPECT_EQ(noisy.states.front(), clean.states.front());
  EXPECT_NE(noisy.states, clean.states);
  EXPECT_EQ(noisy.states, again.states);
  EXPECT_EQ(noisy.actions, again.actions);

  const double limit = world.options().action_limits.max_translation_m;
  for (const auto& a : noisy.actions) {
    for (int i = 0; i < 3; ++i) EXPECT_LE(std::abs(a[static_cast<std::size_t>(i)]), limit);
  }
  // each recorded action is what a fresh expert decides in the recorded state before it, and
  // is not what the world executed there
  sim::ScriptedExpert expert(task.expert);
  int executed_differs = 0;
  for (std::size_t t = 0; t < noisy.actions.size(); ++t) {
    world.restore_state(noisy.states[t]);
    ASSERT_EQ(expert.act(world), noisy.actions[t]) << "step " << t;
    world.step(noisy.actions[t]);
    executed_differs += world.save_state() != noisy.states[t + 1] ? 1 : 0;
  }
  EXPECT_GT(executed_differs, 0);
}

TEST(ExpertRecording, AStagedStartBeginsWithAnotherTasksGoalMetAndIsStillSolved) {
  const sim::Scene scene = sim::load_scene("drawer");
  const std::vector<sim::Task> tasks = sim::load_tasks(scene);
  const sim::Task task = sim::find_task(scene, "close_drawer");
  // the first seed the manifest stages for this task
  std::uint64_t seed = 0;
  while (sim::episode_start(scene, task, tasks, seed, true).staged_tasks.empty()) ++seed;
  sim::World world(scene);
  ExpertRecordingOptions options = state_only(0);
  const sim::EpisodeRecord ordinary = record_expert_episode(world, nullptr, task, seed, options);
  options.staged_start = true;
  const sim::EpisodeRecord staged = record_expert_episode(world, nullptr, task, seed, options);
  EXPECT_NE(staged.states.front(), ordinary.states.front());
  // the recorded start is the staged one, and the record replays from it
  world.reset(seed, sim::episode_start(scene, task, tasks, seed, true).conditions);
  EXPECT_EQ(world.save_state(), staged.states.front());
  EXPECT_TRUE(staged.summary.progress.success);
  EXPECT_NO_THROW(sim::validate_episode_record(staged));
  EXPECT_EQ(staged.summary.start.staged_tasks,
            sim::episode_start(scene, task, tasks, seed, true).staged_tasks);
  EXPECT_FALSE(staged.summary.start.staged_by_expert);
  EXPECT_TRUE(ordinary.summary.start.staged_tasks.empty());
}

TEST(ExpertRecording, RefusesBadNoiseAndFramesWithoutARenderer) {
  const sim::Scene scene = sim::load_scene("drawer");
  const sim::Task task = sim::find_task(scene, "open_drawer");
  sim::World world(scene);
  EXPECT_THROW(record_expert_episode(world, nullptr, task, 0, state_only(-0.01)),
               std::invalid_argument);
  EXPECT_THROW(record_expert_episode(world, nullptr, task, 0, state_only(std::nan(""))),
               std::invalid_argument);
  EXPECT_THROW(record_expert_episode(world, nullptr, task, 0, ExpertRecordingOptions{}),
               std::invalid_argument);
}

class RecordDemosTest : public ::testing::Test {
 protected:
  void SetUp() override { fs::remove_all(dir_); }
  void TearDown() override { fs::remove_all(dir_); }

  // every recorded (task, seed) of a folder with its states and actions
  using Trajectories = std::map<std::pair<std::string, std::uint64_t>,
                                std::pair<std::vector<sim::WorldState>, std::vector<sim::Action>>>;
  static Trajectories read_folder(const fs::path& dir) {
    Trajectories out;
    for (const auto& entry : fs::directory_iterator(dir)) {
      if (entry.path().extension() != ".h5") continue;
      sim::EpisodeRecord r = sim::read_episode_file(entry.path());
      EXPECT_EQ(r.summary.kind, "demo");
      EXPECT_TRUE(r.summary.cameras.empty());
      out[{r.summary.task, r.summary.seed}] = {std::move(r.states), std::move(r.actions)};
    }
    return out;
  }

  // state-only demos of the drawer's open and close tasks, seeds 100 apart per task
  static DemoPlan open_and_close(const sim::Scene& drawer, int episodes_per_task,
                                 std::uint64_t first_seed) {
    DemoPlan plan;
    plan.tasks = select_demo_tasks(drawer, std::nullopt, "open_drawer,close_drawer");
    plan.episodes_per_task = episodes_per_task;
    plan.first_seed = first_seed;
    plan.seed_stride = 100;
    plan.recording = state_only(0.0);
    return plan;
  }

  fs::path dir_ = fs::temp_directory_path() / ("tra_demos_test_" + std::to_string(::getpid()));
};

TEST_F(RecordDemosTest, TheSameEpisodesWhateverTheNumberOfWorkers) {
  const sim::Scene scene = sim::load_scene("drawer");
  DemoPlan plan;
  plan.tasks = select_demo_tasks(scene, std::nullopt, "training");
  plan.episodes_per_task = 1;
  plan.first_seed = 5;
  plan.recording = state_only(0.005);

  std::map<int, Trajectories> by_workers;
  for (const int workers : {1, 3}) {
    plan.workers = workers;
    const fs::path dir = dir_ / std::to_string(workers);
    EpisodeIndex index(dir);
    int written = 0;
    const DemoCounts counts =
        record_demos(scene, plan, index,
                     [&](const sim::EpisodeSummary& e, const fs::path& file, const DemoCounts& so) {
                       ++written;
                       EXPECT_EQ(so.episodes, written);
                       EXPECT_TRUE(fs::exists(file)) << file;
                       EXPECT_TRUE(index.find(e.id).has_value()) << e.id;
                     });
    EXPECT_EQ(written, 3);
    EXPECT_EQ(counts.episodes, 3);
    ASSERT_EQ(counts.tasks.size(), 3u);
    for (const auto& t : counts.tasks) EXPECT_EQ(t.episodes, 1) << t.id;
    EXPECT_EQ(index.list().size(), 3u);
    by_workers[workers] = read_folder(dir);
  }
  ASSERT_EQ(by_workers[1].size(), 3u);
  EXPECT_EQ(by_workers[1].count({"close_drawer", 5}), 1u);
  EXPECT_TRUE(by_workers[1] == by_workers[3]);
}

TEST_F(RecordDemosTest, ASeedWhoseStartDivergesIsSkippedAndTheRunGoesOn) {
  // seed 2500019's staged start, with the arm away, is a layout MuJoCo cannot settle: it once
  // ended a run of 2800 demonstrations at its 771st
  const sim::Scene scene = sim::load_scene("task_generalization");
  DemoPlan plan;
  plan.tasks = select_demo_tasks(scene, "put_spoon_b_on_plate_b", std::nullopt);
  plan.episodes_per_task = 3;
  plan.first_seed = 2500018;
  plan.workers = 2;
  plan.recording = state_only(0.0);
  plan.recording.staged_start = true;
  plan.recording.arm_start_probability = 0.5;
  EpisodeIndex index(dir_);
  const DemoCounts counts = record_demos(scene, plan, index, {});
  EXPECT_EQ(counts.episodes, 2);
  EXPECT_EQ(index.list().size(), 2u);
  ASSERT_EQ(counts.diverged.size(), 1u);
  EXPECT_NE(counts.diverged[0].find("put_spoon_b_on_plate_b seed 2500019: "), std::string::npos)
      << counts.diverged[0];
  EXPECT_NE(counts.diverged[0].find("diverged"), std::string::npos) << counts.diverged[0];
}

TEST_F(RecordDemosTest, ASeedStrideGivesEachTaskSeedsOfItsOwn) {
  const sim::Scene scene = sim::load_scene("drawer");
  DemoPlan plan = open_and_close(scene, 2, 7);
  EpisodeIndex index(dir_);
  record_demos(scene, plan, index, {});
  std::set<std::pair<std::string, std::uint64_t>> seeds;
  for (const auto& [key, trajectory] : read_folder(dir_)) seeds.insert(key);
  EXPECT_EQ(seeds, (std::set<std::pair<std::string, std::uint64_t>>{
                       {"open_drawer", 7}, {"open_drawer", 8}, {"close_drawer", 107}, {"close_drawer", 108}}));

  plan.seed_stride = 1;  // task 2's first seed would be task 1's second
  try {
    record_demos(scene, plan, index, {});
    FAIL() << "an overlapping stride is taken";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("a seed stride of 1 overlaps the 2 seeds of each task"),
              std::string::npos)
        << e.what();
  }
}

TEST_F(RecordDemosTest, AResumedRunRecordsOnlyTheSeedsNotInTheFolderYet) {
  const sim::Scene scene = sim::load_scene("drawer");
  DemoPlan plan = open_and_close(scene, 1, 11);
  EpisodeIndex index(dir_);
  record_demos(scene, plan, index, {});
  const Trajectories first = read_folder(dir_);
  ASSERT_EQ(first.size(), 2u);

  plan.episodes_per_task = 3;
  plan.resume = true;
  std::vector<std::pair<std::string, std::uint64_t>> written;
  const DemoCounts counts =
      record_demos(scene, plan, index, [&](const sim::EpisodeSummary& e, const fs::path&, const DemoCounts& so) {
        written.emplace_back(e.task, e.seed);
        EXPECT_EQ(so.resumed, 2);
        EXPECT_EQ(so.episodes, 2 + static_cast<int>(written.size()));
      });
  std::sort(written.begin(), written.end());
  EXPECT_EQ(written, (std::vector<std::pair<std::string, std::uint64_t>>{
                         {"close_drawer", 112}, {"close_drawer", 113}, {"open_drawer", 12}, {"open_drawer", 13}}));
  EXPECT_EQ(counts.episodes, 6);
  EXPECT_EQ(counts.resumed, 2);
  for (const auto& t : counts.tasks) EXPECT_EQ(t.episodes, 3) << t.id;
  EXPECT_EQ(index.list().size(), 6u) << "the first run's episodes are not recorded again";
  const Trajectories all = read_folder(dir_);
  for (const auto& [key, trajectory] : first) EXPECT_TRUE(all.at(key) == trajectory) << key.first;

  // resuming a finished run records nothing
  written.clear();
  EXPECT_EQ(record_demos(scene, plan, index, [&](const sim::EpisodeSummary& e, const fs::path&,
                                                 const DemoCounts&) { written.emplace_back(e.task, e.seed); })
                .episodes,
            6);
  EXPECT_TRUE(written.empty());
}

TEST_F(RecordDemosTest, RefusesATaskOfAnotherScene) {
  DemoPlan plan;
  plan.tasks = {sim::find_task(sim::load_scene("drawer"), "open_drawer")};
  plan.recording = state_only(0);
  EpisodeIndex index(dir_);
  EXPECT_THROW(record_demos(sim::load_scene("semantic_generalization"), plan, index),
               std::invalid_argument);
}

}  // namespace
}  // namespace tra::station
