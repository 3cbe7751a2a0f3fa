// The numbers `station eval` reports: Wilson intervals, Fisher's exact test and the Mann-Whitney
// test against published or exact values, and the table of a fixed set of episodes as Markdown,
// JSON and SVG.

#include <gtest/gtest.h>

#include <cmath>
#include <stdexcept>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "eval/stats.h"
#include "eval/table.h"

namespace tra::station::eval {
namespace {

using nlohmann::json;

TEST(WilsonIntervalTest, MatchesPublishedValues) {
  // R's binom::binom.wilson(8, 10): 0.4901625, 0.9433178
  const Interval eight_of_ten = wilson_interval(8, 10);
  EXPECT_NEAR(eight_of_ten.low, 0.4901625, 1e-6);
  EXPECT_NEAR(eight_of_ten.high, 0.9433178, 1e-6);
  // at the ends the interval is not empty: 0/20 reaches 16.1%, 20/20 starts at 83.9%
  const Interval none = wilson_interval(0, 20), all = wilson_interval(20, 20);
  EXPECT_DOUBLE_EQ(none.low, 0.0);
  EXPECT_NEAR(none.high, 0.1611252, 1e-6);
  EXPECT_NEAR(all.low, 0.8388748, 1e-6);
  EXPECT_DOUBLE_EQ(all.high, 1.0);
}

TEST(WilsonIntervalTest, NoTrialsSayNothingAndBadCountsAreRefused) {
  const Interval nothing = wilson_interval(0, 0);
  EXPECT_EQ(nothing.low, 0.0);
  EXPECT_EQ(nothing.high, 1.0);
  EXPECT_THROW(wilson_interval(3, 2), std::invalid_argument);
  EXPECT_THROW(wilson_interval(-1, 2), std::invalid_argument);
}

TEST(FisherExactTest, MatchesPublishedValues) {
  // Fisher's lady tasting tea: 3 of 4 cups right each way, p = 34/70
  EXPECT_NEAR(fisher_exact_two_sided(3, 1, 1, 3), 34.0 / 70.0, 1e-12);
  // the dieting example of Fisher's test's Wikipedia article: p = 0.002759
  EXPECT_NEAR(fisher_exact_two_sided(1, 9, 11, 3), 0.002759456, 1e-8);
  // two equal arms are not told apart at all
  EXPECT_NEAR(fisher_exact_two_sided(10, 10, 10, 10), 1.0, 1e-12);
  EXPECT_LE(fisher_exact_two_sided(10, 10, 10, 10), 1.0);
  // 16/20 against 6/20, as an evaluation would meet it; the test is symmetric in its arms
  EXPECT_NEAR(fisher_exact_two_sided(16, 4, 6, 14), 0.003641027, 1e-8);
  EXPECT_DOUBLE_EQ(fisher_exact_two_sided(16, 4, 6, 14), fisher_exact_two_sided(6, 14, 16, 4));
  EXPECT_THROW(fisher_exact_two_sided(1, -1, 0, 0), std::invalid_argument);
}

// two tasks of two sets; tra and lcbc with language, tra and gcbc with goals
std::vector<EpisodeOutcome> fixed_outcomes() {
  std::vector<EpisodeOutcome> out;
  auto add = [&](const std::string& set, const std::string& task, const std::string& method,
                 const std::string& conditioning, const std::vector<double>& partials) {
    std::uint64_t seed = 1000;
    for (const double p : partials) {
      out.push_back({"scene", task, set, method, method + "-ckpt", conditioning, seed++, p == 1.0,
                     p, 10, task + "-" + method + "-" + std::to_string(seed), {}});
    }
  };
  add("A one-step", "open_drawer", "lcbc", "language", {1, 0, 0.5, 0});
  add("A one-step", "open_drawer", "tra", "language", {1, 1, 1, 0.5});
  add("A one-step", "open_drawer", "tra", "goal", {1, 1, 0, 0});
  add("A one-step", "open_drawer", "gcbc", "goal", {0, 0, 0, 0});
  add("C semantic generalisation", "food_on_plate", "tra", "language", {1, 0.5});
  add("C semantic generalisation", "food_on_plate", "lcbc", "language", {0, 0});
  return out;
}

TEST(MannWhitneyTest, MatchesExactValues) {
  // SciPy's documented example (Conover): ages of 5 men against 4 women, exact p = 14/126
  EXPECT_NEAR(mann_whitney_exact_two_sided({19, 22, 16, 29, 24}, {20, 11, 17, 12}), 1.0 / 9.0,
              1e-12);
  // samples wholly apart: 2 of the C(8, 4) = 70 splits are as extreme
  EXPECT_NEAR(mann_whitney_exact_two_sided({1, 2, 3, 4}, {5, 6, 7, 8}), 2.0 / 70.0, 1e-12);
  // interleaved: rank sum 4 against a mean of 5; 4 of the 6 splits lie as far out
  EXPECT_NEAR(mann_whitney_exact_two_sided({1, 3}, {2, 4}), 4.0 / 6.0, 1e-12);
  // ties share their mean rank (round twelve's TRA against AWR, successes of 60 per seed): ranks
  // 5, 2.5, 6 against 2, 1, 2.5 give 13.5 against a mean of 10.5, and 6 of 20 splits lie as far
  EXPECT_NEAR(mann_whitney_exact_two_sided({16, 1, 19}, {4, 0, 1}), 6.0 / 20.0, 1e-12);
  EXPECT_DOUBLE_EQ(mann_whitney_exact_two_sided({16, 1, 19}, {4, 0, 1}),
                   mann_whitney_exact_two_sided({4, 0, 1}, {16, 1, 19}));
  EXPECT_DOUBLE_EQ(mann_whitney_exact_two_sided({0, 0}, {0, 0, 0}), 1.0);
  EXPECT_THROW(mann_whitney_exact_two_sided({}, {1}), std::invalid_argument);
  EXPECT_THROW(mann_whitney_exact_two_sided(std::vector<double>(12, 0), std::vector<double>(13, 1)),
               std::invalid_argument);
  EXPECT_NEAR(mann_whitney_smallest_p(3, 3), 0.1, 1e-12);
  EXPECT_NEAR(mann_whitney_smallest_p(4, 4), 2.0 / 70.0, 1e-12);
  EXPECT_DOUBLE_EQ(mann_whitney_smallest_p(1, 1), 1.0);
}

TEST(EvalTableTest, CountsFixedEpisodesIntoTheExpectedMarkdown) {
  const EvalTable table = summarise(fixed_outcomes());
  EXPECT_EQ(table.methods, (std::vector<std::string>{"tra", "lcbc", "gcbc"}));
  EXPECT_EQ(table.conditionings, (std::vector<std::string>{"language", "goal"}));
  const std::string expected = R"(Success of episodes, rate, Wilson 95% interval and mean partial success.

### Per task, language

| set / task | tra | lcbc | gcbc |
|---|---|---|---|
| A one-step / open_drawer | 3/4 · 75% [30, 95] · 0.88 | 1/4 · 25% [5, 70] · 0.38 | – |
| C semantic generalisation / food_on_plate | 1/2 · 50% [9, 91] · 0.75 | 0/2 · 0% [0, 66] · 0.00 | – |

### Per task, goal

| set / task | tra | lcbc | gcbc |
|---|---|---|---|
| A one-step / open_drawer | 2/4 · 50% [15, 85] · 0.50 | – | 0/4 · 0% [0, 49] · 0.00 |

### Per set

| set, conditioning | tra | lcbc | gcbc |
|---|---|---|---|
| A one-step, language | 3/4 · 75% [30, 95] | 1/4 · 25% [5, 70] | – |
| A one-step, goal | 2/4 · 50% [15, 85] | – | 0/4 · 0% [0, 49] |
| C semantic generalisation, language | 1/2 · 50% [9, 91] | 0/2 · 0% [0, 66] | – |

### tra against each baseline (Fisher's exact test, two-sided)

| set | conditioning | baseline | tra | baseline | p |
|---|---|---|---|---|---|
| A one-step | language | lcbc | 3/4 | 1/4 | 0.486 |
| A one-step | goal | gcbc | 2/4 | 0/4 | 0.429 |
| C semantic generalisation | language | lcbc | 1/2 | 0/2 | 1 |

\* p < 0.05
)";
  EXPECT_EQ(to_markdown(table), expected);
}

// equal as JSON, numbers to within `tolerance`
void expect_json_near(const json& actual, const json& expected, const std::string& path,
                      double tolerance = 5e-5) {
  if (expected.is_number() && actual.is_number()) {
    EXPECT_NEAR(actual.get<double>(), expected.get<double>(), tolerance) << path;
    return;
  }
  ASSERT_EQ(actual.type(), expected.type()) << path << ": " << actual.dump();
  if (expected.is_object()) {
    ASSERT_EQ(actual.size(), expected.size()) << path << ": " << actual.dump();
    for (const auto& [key, value] : expected.items()) {
      ASSERT_TRUE(actual.contains(key)) << path << "." << key;
      expect_json_near(actual[key], value, path + "." + key, tolerance);
    }
  } else if (expected.is_array()) {
    ASSERT_EQ(actual.size(), expected.size()) << path << ": " << actual.dump();
    for (std::size_t i = 0; i < expected.size(); ++i) {
      expect_json_near(actual[i], expected[i], path + "[" + std::to_string(i) + "]", tolerance);
    }
  } else {
    EXPECT_EQ(actual, expected) << path;
  }
}

TEST(EvalTableTest, TheJsonHoldsTheSameNumbers) {
  const json actual = to_json(summarise(fixed_outcomes()));
  const json expected = json::parse(R"({
    "reference": "tra", "methods": ["tra", "lcbc", "gcbc"], "conditionings": ["language", "goal"],
    "tasks": [
      {"set": "A one-step", "task": "open_drawer", "method": "tra", "conditioning": "language",
       "episodes": 4, "successes": 3, "success_rate": 0.75, "wilson95": [0.3006, 0.9544],
       "mean_partial": 0.875},
      {"set": "A one-step", "task": "open_drawer", "method": "lcbc", "conditioning": "language",
       "episodes": 4, "successes": 1, "success_rate": 0.25, "wilson95": [0.0456, 0.6994],
       "mean_partial": 0.375},
      {"set": "A one-step", "task": "open_drawer", "method": "tra", "conditioning": "goal",
       "episodes": 4, "successes": 2, "success_rate": 0.5, "wilson95": [0.1500, 0.8500],
       "mean_partial": 0.5},
      {"set": "A one-step", "task": "open_drawer", "method": "gcbc", "conditioning": "goal",
       "episodes": 4, "successes": 0, "success_rate": 0.0, "wilson95": [0.0, 0.4899],
       "mean_partial": 0.0},
      {"set": "C semantic generalisation", "task": "food_on_plate", "method": "tra",
       "conditioning": "language", "episodes": 2, "successes": 1, "success_rate": 0.5,
       "wilson95": [0.0945, 0.9055], "mean_partial": 0.75},
      {"set": "C semantic generalisation", "task": "food_on_plate", "method": "lcbc",
       "conditioning": "language", "episodes": 2, "successes": 0, "success_rate": 0.0,
       "wilson95": [0.0, 0.6576], "mean_partial": 0.0}],
    "sets": [
      {"set": "A one-step", "method": "tra", "conditioning": "language", "episodes": 4,
       "successes": 3, "success_rate": 0.75, "wilson95": [0.3006, 0.9544], "mean_partial": 0.875,
       "tasks_unequal": false},
      {"set": "A one-step", "method": "lcbc", "conditioning": "language", "episodes": 4,
       "successes": 1, "success_rate": 0.25, "wilson95": [0.0456, 0.6994], "mean_partial": 0.375,
       "tasks_unequal": false},
      {"set": "A one-step", "method": "tra", "conditioning": "goal", "episodes": 4,
       "successes": 2, "success_rate": 0.5, "wilson95": [0.1500, 0.8500], "mean_partial": 0.5,
       "tasks_unequal": false},
      {"set": "A one-step", "method": "gcbc", "conditioning": "goal", "episodes": 4,
       "successes": 0, "success_rate": 0.0, "wilson95": [0.0, 0.4899], "mean_partial": 0.0,
       "tasks_unequal": false},
      {"set": "C semantic generalisation", "method": "tra", "conditioning": "language",
       "episodes": 2, "successes": 1, "success_rate": 0.5, "wilson95": [0.0945, 0.9055],
       "mean_partial": 0.75, "tasks_unequal": false},
      {"set": "C semantic generalisation", "method": "lcbc", "conditioning": "language",
       "episodes": 2, "successes": 0, "success_rate": 0.0, "wilson95": [0.0, 0.6576],
       "mean_partial": 0.0, "tasks_unequal": false}],
    "comparisons": [
      {"set": "A one-step", "conditioning": "language", "baseline": "lcbc",
       "reference": {"successes": 3, "episodes": 4},
       "baseline_result": {"successes": 1, "episodes": 4}, "p_value": 0.4857, "significant": false},
      {"set": "A one-step", "conditioning": "goal", "baseline": "gcbc",
       "reference": {"successes": 2, "episodes": 4},
       "baseline_result": {"successes": 0, "episodes": 4}, "p_value": 0.4286, "significant": false},
      {"set": "C semantic generalisation", "conditioning": "language", "baseline": "lcbc",
       "reference": {"successes": 1, "episodes": 2},
       "baseline_result": {"successes": 0, "episodes": 2}, "p_value": 1.0, "significant": false}],
    "sub_goals": [],
    "per_checkpoint": [
      {"set": "A one-step", "method": "tra", "conditioning": "language",
       "checkpoint": "tra-ckpt", "episodes": 4, "successes": 3},
      {"set": "A one-step", "method": "lcbc", "conditioning": "language",
       "checkpoint": "lcbc-ckpt", "episodes": 4, "successes": 1},
      {"set": "A one-step", "method": "tra", "conditioning": "goal",
       "checkpoint": "tra-ckpt", "episodes": 4, "successes": 2},
      {"set": "A one-step", "method": "gcbc", "conditioning": "goal",
       "checkpoint": "gcbc-ckpt", "episodes": 4, "successes": 0},
      {"set": "C semantic generalisation", "method": "tra", "conditioning": "language",
       "checkpoint": "tra-ckpt", "episodes": 2, "successes": 1},
      {"set": "C semantic generalisation", "method": "lcbc", "conditioning": "language",
       "checkpoint": "lcbc-ckpt", "episodes": 2, "successes": 0}],
    "checkpoint_comparisons": []
  })");
  expect_json_near(actual, expected, "table");
}

TEST(EvalTableTest, TheChartIsAnSvgWithABarPerSetMethodAndConditioning) {
  const std::string svg = to_svg(summarise(fixed_outcomes()));
  EXPECT_EQ(svg.rfind("<svg xmlns=\"http://www.w3.org/2000/svg\"", 0), 0u);
  EXPECT_NE(svg.find("</svg>"), std::string::npos);
  std::size_t bars = 0;
  for (std::size_t at = svg.find("<title>"); at != std::string::npos; at = svg.find("<title>", at + 1)) {
    ++bars;
  }
  EXPECT_EQ(bars, 6u) << "one bar per set cell: " << svg;
  EXPECT_NE(svg.find("<title>gcbc, A one-step: 0/4 · 0% [0, 49]</title>"), std::string::npos);
}

TEST(EvalTableTest, SignificantDifferencesAreMarked) {
  std::vector<EpisodeOutcome> outcomes;
  for (int i = 0; i < 20; ++i) {
    outcomes.push_back({"s", "t", "B task concatenation", "tra", "a", "language",
                        static_cast<std::uint64_t>(i), i < 16, i < 16 ? 1.0 : 0.0, 5, "", {}});
    outcomes.push_back({"s", "t", "B task concatenation", "lcbc", "b", "language",
                        static_cast<std::uint64_t>(i), i < 6, i < 6 ? 1.0 : 0.0, 5, "", {}});
  }
  const EvalTable table = summarise(outcomes);
  ASSERT_EQ(table.comparisons.size(), 1u);
  EXPECT_NEAR(table.comparisons[0].p_value, 0.003641027, 1e-8);
  EXPECT_NE(to_markdown(table).find("| 16/20 | 6/20 | 0.00364 * |"), std::string::npos)
      << to_markdown(table);
}

TEST(EvalTableTest, ASetOfTasksWithUnequalEpisodesIsMarkedAsPooled) {
  // tra ran 6 seeds of task t and 2 of u (two runs combined), lcbc 2 of each
  std::vector<EpisodeOutcome> outcomes;
  auto add = [&](const std::string& task, const std::string& method, int seeds) {
    for (int i = 0; i < seeds; ++i) {
      outcomes.push_back({"s", task, "D dependency", method, method, "language",
                          static_cast<std::uint64_t>(i), i == 0, 0.0, 5, "", {}});
    }
  };
  add("t", "tra", 6);
  add("u", "tra", 2);
  add("t", "lcbc", 2);
  add("u", "lcbc", 2);
  const EvalTable table = summarise(outcomes);
  ASSERT_EQ(table.sets.size(), 2u);
  EXPECT_TRUE(table.sets[0].tasks_unequal) << table.sets[0].method;
  EXPECT_FALSE(table.sets[1].tasks_unequal) << table.sets[1].method;
  const std::string markdown = to_markdown(table);
  EXPECT_NE(markdown.find("| D dependency, language † | 2/8 "), std::string::npos) << markdown;
  EXPECT_NE(markdown.find("† its tasks have unequal episodes"), std::string::npos) << markdown;
  EXPECT_EQ(to_json(table)["sets"][0]["tasks_unequal"], true);
  EXPECT_EQ(to_json(table)["sets"][1]["tasks_unequal"], false);

  outcomes.resize(6);  // tra on t alone: one task, nothing pooled
  const std::string alone = to_markdown(summarise(outcomes));
  EXPECT_EQ(alone.find("†"), std::string::npos) << alone;
}

TEST(EvalTableTest, SubGoalsOfMultiStepTasksSayWhichStagesEachMethodDid) {
  std::vector<EpisodeOutcome> outcomes;
  std::uint64_t seed = 0;
  auto add = [&](const std::string& task, const std::string& method, std::vector<SubGoalMet> sub_goals) {
    bool all = !sub_goals.empty();
    for (const SubGoalMet& g : sub_goals) all &= g.met;
    outcomes.push_back({"s", task, "C semantic generalisation", method, method + "-ckpt", "goal", seed++,
                        all, 0, 5, "", std::move(sub_goals)});
  };
  auto plate = [](bool sushi, bool corn) {
    return std::vector<SubGoalMet>{{"sushi on plate", sushi}, {"corn on plate", corn}};
  };
  add("food_on_plate", "tra", plate(false, true));
  add("food_on_plate", "tra", plate(false, true));
  add("food_on_plate", "tra", plate(false, false));
  add("food_on_plate", "tra", plate(true, true));
  add("food_on_plate", "grif", plate(false, false));
  add("food_on_plate", "grif", plate(false, true));
  add("food_on_plate", "grif", {});  // sub-goals not known: counted in success, not here
  add("food_on_plate", "grif", {{"sushi on plate", true}, {"corn beside plate", true}});  // another version
  add("put_corn_on_plate", "tra", {{"corn on plate", true}});  // one step: no stages to tell apart
  // a sequence: the sushi in the pot before the corn is on the plate holds, but out of order
  auto corn_then_sushi = [&](const std::string& method, bool corn, bool sushi, bool sushi_first) {
    EpisodeOutcome o;
    o.scene = "d";
    o.task = "corn_plate_then_sushi_pot";
    o.set = "D tasks with dependency";
    o.method = method;
    o.checkpoint = method + "-ckpt";
    o.conditioning = "goal";
    o.seed = seed++;
    o.success = corn && sushi;
    o.steps = 5;
    o.sub_goals = {{"corn on plate", corn}, {"sushi inside pot", sushi, sushi_first}};
    outcomes.push_back(o);
  };
  corn_then_sushi("tra", false, false, true);
  corn_then_sushi("tra", false, false, true);
  corn_then_sushi("tra", true, true, false);
  corn_then_sushi("tra", false, false, false);
  corn_then_sushi("grif", false, false, false);
  const EvalTable table = summarise(outcomes);
  ASSERT_EQ(table.sub_goals.size(), 4u);
  EXPECT_EQ(table.sub_goals[2].task, "corn_plate_then_sushi_pot");
  EXPECT_EQ(table.sub_goals[2].out_of_order, (std::vector<int>{0, 2}));
  EXPECT_EQ(table.sub_goals[2].none, 1)
      << "an episode with a stage done out of order did something";
  EXPECT_EQ(table.sub_goals[0].method, "tra");
  EXPECT_EQ(table.sub_goals[0].met, (std::vector<int>{1, 3}));
  EXPECT_EQ(table.sub_goals[0].none, 1);
  EXPECT_EQ(table.sub_goals[1].episodes, 2);
  const std::string markdown = to_markdown(table);
  const std::string expected = R"(
### Sub-goals at the end, goal

Episodes of each multi-step task that ended with each of its sub-goals met, in the task's order; "+N out of order": N more ended with it holding, but done before the sub-goal ahead of it; "none": episodes that ended with no sub-goal holding.

| set / task / sub-goal | tra | grif |
|---|---|---|
| C semantic generalisation / food_on_plate / 1. sushi on plate | 1/4 | 0/2 |
| C semantic generalisation / food_on_plate / 2. corn on plate | 3/4 | 1/2 |
| C semantic generalisation / food_on_plate / none | 1/4 | 1/2 |
| D tasks with dependency / corn_plate_then_sushi_pot / 1. corn on plate | 1/4 | 0/1 |
| D tasks with dependency / corn_plate_then_sushi_pot / 2. sushi inside pot | 1/4 (+2 out of order) | 0/1 |
| D tasks with dependency / corn_plate_then_sushi_pot / none | 1/4 | 1/1 |
)";
  ASSERT_GE(markdown.size(), expected.size());
  EXPECT_EQ(markdown.substr(markdown.size() - expected.size()), expected) << markdown;
  const json cell = to_json(table)["sub_goals"][1];
  expect_json_near(cell,
                   json::parse(R"({"set": "C semantic generalisation", "task": "food_on_plate",
      "method": "grif", "conditioning": "goal", "episodes": 2, "none": 1,
      "sub_goals": [{"description": "sushi on plate", "met": 0, "out_of_order": 0},
                    {"description": "corn on plate", "met": 1, "out_of_order": 0}]})"),
                   "sub_goals[1]");
  expect_json_near(
      to_json(table)["sub_goals"][2]["sub_goals"][1],
      json::parse(R"({"description": "sushi inside pot", "met": 1, "out_of_order": 2})"),
      "sub_goals[2].sub_goals[1]");
}

TEST(EvalTableTest, MethodsOfSeveralCheckpointsAreComparedOverThemToo) {
  // round twelve's take_mushroom_out with language, successes of 60 per training seed
  std::vector<EpisodeOutcome> outcomes;
  auto add = [&](const std::string& method, const std::string& checkpoint, int successes) {
    for (int i = 0; i < 60; ++i) {
      outcomes.push_back({"s", "take_mushroom_out", "D dependency", method, checkpoint,
                          "language", static_cast<std::uint64_t>(1020 + i), i < successes,
                          0.0, 5, "", {}});
    }
  };
  add("tra", "tra-s0", 16);
  add("tra", "tra-s1", 1);
  add("tra", "tra-s2", 19);
  add("grif", "grif-s0", 6);
  add("grif", "grif-s1", 0);
  add("grif", "grif-s2", 7);
  add("awr", "awr-s0", 4);  // one checkpoint: in the episode test only
  const EvalTable table = summarise(outcomes);
  ASSERT_EQ(table.checkpoints.size(), 7u);
  EXPECT_EQ(table.checkpoints[1].checkpoint, "tra-s1");
  EXPECT_EQ(table.checkpoints[1].successes, 1);
  ASSERT_EQ(table.comparisons.size(), 2u);
  EXPECT_LT(table.comparisons[0].p_value, 0.001) << "36/180 against 13/180 over episodes";
  ASSERT_EQ(table.checkpoint_comparisons.size(), 1u) << "awr has one checkpoint";
  const CheckpointComparison& c = table.checkpoint_comparisons[0];
  EXPECT_EQ(c.baseline, "grif");
  EXPECT_EQ(c.reference_rates, (std::vector<double>{16 / 60.0, 1 / 60.0, 19 / 60.0}));
  // tra's ranks 5, 2, 6 (sum 13 against a mean of 10.5): 8 of the 20 splits lie as far out
  EXPECT_NEAR(c.p_value, 8.0 / 20.0, 1e-12);
  EXPECT_NEAR(c.smallest_p, 0.1, 1e-12);

  const std::string markdown = to_markdown(table);
  const std::string expected = R"(
### Per checkpoint

Successes of each checkpoint (training seed) of the methods with two or more in a set.

| set, conditioning | method | checkpoints |
|---|---|---|
| D dependency, language | tra | 16/60 (tra-s0), 1/60 (tra-s1), 19/60 (tra-s2) |
| D dependency, language | grif | 6/60 (grif-s0), 0/60 (grif-s1), 7/60 (grif-s2) |

### tra against each baseline over checkpoints (Mann-Whitney, exact, two-sided)

Each checkpoint's success rate is one sample, so the spread between training seeds counts; "smallest p": the least this test can give with so few checkpoints.

| set | conditioning | baseline | tra | baseline | p | smallest p |
|---|---|---|---|---|---|---|
| D dependency | language | grif | 27%, 2%, 32% | 10%, 0%, 12% | 0.4 | 0.1 |
)";
  ASSERT_GE(markdown.size(), expected.size());
  EXPECT_EQ(markdown.substr(markdown.size() - expected.size()), expected) << markdown;
  expect_json_near(to_json(table)["checkpoint_comparisons"][0],
                   json::parse(R"({"set": "D dependency", "conditioning": "language",
      "baseline": "grif", "reference_rates": [0.26667, 0.01667, 0.31667],
      "baseline_rates": [0.1, 0.0, 0.11667], "p_value": 0.4, "smallest_p": 0.1,
      "significant": false})"),
                   "checkpoint_comparisons[0]", 1e-4);

  EXPECT_EQ(to_markdown(summarise(fixed_outcomes())).find("Per checkpoint"), std::string::npos)
      << "one checkpoint a method: no checkpoint tables";
}

}  // namespace
}  // namespace tra::station::eval
