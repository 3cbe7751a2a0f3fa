// Cross-stage stitching (Dataset::stitch, SamplerOptions::stitch) on hand-made demonstrations:
// it joins only those where one ends as the other starts, and a stitched row reads the two one
// after the other.

#include <gtest/gtest.h>

#include <algorithm>
#include <set>
#include <utility>

#include "policy/dataset.h"

namespace tra::policy {
namespace {

const std::vector<std::string> kTasks = {"put_a", "put_b", "put_c"};
const std::vector<std::string> kInstructions = {"put a", "put b", "put c"};

// a demonstration of task `task` (its index) whose start had `staged` done already; its one
// observation value is 100 * number + step, so that a row tells where it came from
DatasetEpisode demo(int number, int task, std::vector<std::string> staged, int steps = 4) {
  DatasetEpisode e;
  e.id = std::to_string(number).insert(0, 1, 'e');  // not "e" + ...: GCC 12 warns falsely
  e.task = kTasks[static_cast<std::size_t>(task)];
  e.task_index = task;
  e.steps = steps;
  for (int t = 0; t <= steps; ++t) e.observations.push_back(static_cast<float>(100 * number + t));
  for (int t = 0; t < steps; ++t) {
    e.actions.insert(e.actions.end(), {static_cast<float>(100 * number + t), 0, 0, 0, 0, 0, 1});
  }
  e.instructions = {task};
  e.staged_tasks = std::move(staged);
  return e;
}

Dataset hand_made() {
  return Dataset("s", 1,
                 {demo(0, 0, {}),                  // a from nothing: ends with a done
                  demo(1, 1, {"put_a"}),           // b after a: meets 0
                  demo(2, 1, {}),                  // b from nothing: meets no a
                  demo(3, 2, {"put_b", "put_a"}),  // c after a and b (any order): meets 1 and 4
                  demo(4, 0, {"put_b"}),           // a after b: meets 2
                  demo(5, 0, {"put_a"}),           // a again after a: the same task, never joined
                  demo(6, 1, {"put_c"})},          // b after c: no c starts from nothing
                 kTasks, kInstructions);
}

TEST(Stitch, JoinsOnlyTheDemonstrationsWhereOneEndsAsTheOtherStarts) {
  Dataset data = hand_made();
  std::set<std::pair<int, int>> joined;
  for (const StitchJoin& j : data.stitch()) {
    joined.insert({j.first, j.second});
    EXPECT_EQ(data.tasks()[static_cast<std::size_t>(j.task)],
              data.episodes()[static_cast<std::size_t>(j.first)].task + "+" +
                  data.episodes()[static_cast<std::size_t>(j.second)].task);
  }
  EXPECT_EQ(joined, (std::set<std::pair<int, int>>{{0, 1}, {1, 3}, {2, 4}, {4, 3}, {5, 1}}));
  // a composite task for each pair of tasks joined, after the single-step ones
  EXPECT_EQ(std::vector<std::string>(data.tasks().begin(), data.tasks().begin() + 3), kTasks);
  EXPECT_EQ(std::set<std::string>(data.tasks().begin() + 3, data.tasks().end()),
            (std::set<std::string>{"put_a+put_b", "put_b+put_c", "put_b+put_a", "put_a+put_c"}));
  // its sentences, made from both instructions, in the vocabulary's instructions
  const auto a_then_b = std::find(data.tasks().begin(), data.tasks().end(), "put_a+put_b");
  std::set<std::string> sentences;
  for (int i : data.composite_instructions(static_cast<int>(a_then_b - data.tasks().begin()))) {
    sentences.insert(data.instructions()[static_cast<std::size_t>(i)]);
  }
  EXPECT_EQ(sentences, (std::set<std::string>{"put a and then put b", "put a, then put b",
                                              "first put a, then put b"}));
  EXPECT_TRUE(data.composite_instructions(0).empty());
  const std::vector<std::string> words = data.vocabulary().words();
  EXPECT_NE(std::find(words.begin(), words.end(), "then"), words.end());
}

TEST(Stitch, NothingMeetsWithoutStagedStarts) {
  Dataset data("s", 1, {demo(0, 0, {}), demo(1, 1, {}), demo(2, 2, {})}, kTasks, kInstructions);
  EXPECT_TRUE(data.stitch().empty());
  EXPECT_EQ(data.tasks(), kTasks);
}

TEST(Stitch, AStitchedRowActsAsTheFirstAndAimsAtTheSecondsEnd) {
  Dataset data = hand_made();
  const std::vector<StitchJoin> joins = data.stitch();
  SamplerOptions options;
  options.batch_size = 256;
  options.stitch = 1.0;
  options.gamma = 0.7;  // futures on both sides of the seam
  BatchSampler sampler(data, options);
  const Batch b = sampler.next();
  EXPECT_EQ(b.stitched, b.size);
  int across = 0;
  for (int i = 0; i < b.size; ++i) {
    const int first = static_cast<int>(b.observations[i]) / 100;
    const int t = static_cast<int>(b.observations[i]) % 100;
    const auto join = std::find_if(joins.begin(), joins.end(), [&](const StitchJoin& j) {
      return j.first == first && j.task == b.tasks[i];
    });
    ASSERT_NE(join, joins.end()) << "row " << i << " is of no join: episode " << first;
    EXPECT_EQ(b.times[i], t);
    EXPECT_EQ(b.actions[7 * i], b.observations[i]) << "the first demonstration's own action";
    EXPECT_EQ(b.goals[i], 100 * join->second + 4) << "the second's final state";
    const int future_from = static_cast<int>(b.futures[i]) / 100;
    EXPECT_TRUE(future_from == first || future_from == join->second) << b.futures[i];
    across += future_from == join->second ? 1 : 0;
    const std::vector<int>& sentences = data.composite_instructions(b.tasks[i]);
    EXPECT_NE(std::find(sentences.begin(), sentences.end(), b.instructions[i]), sentences.end());
  }
  EXPECT_GT(across, 0);
  EXPECT_LT(across, b.size);
  // off, no row is stitched
  options.stitch = 0.0;
  BatchSampler plain(data, options);
  EXPECT_EQ(plain.next().stitched, 0);
}

}  // namespace
}  // namespace tra::policy
