#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "eval/stats.h"

namespace tra::station::eval {

/// One of a task's sub-goals, and whether an episode ended with it met.
struct SubGoalMet {
  std::string description;
  bool met = false;
  /// Not met, but holding at the end: it came about before the sub-goal ahead of it in a sequence
  /// (sim::done_out_of_order).
  bool out_of_order = false;
};

/// One evaluated episode, as the table counts it.
struct EpisodeOutcome {
  std::string scene;
  std::string task;
  std::string set;           ///< the task's evaluation set (SuiteTask::set)
  std::string method;        ///< the arm of the comparison: "tra", "gcbc", ...
  std::string checkpoint;    ///< the checkpoint id that drove it
  std::string conditioning;  ///< "language" or "goal"
  std::uint64_t seed = 0;
  bool success = false;
  double partial = 0;        ///< the task's partial success in [0, 1]
  int steps = 0;
  std::string episode_id;    ///< its recording
  /// The task's sub-goals in its order, as the episode ended (empty: not known).
  std::vector<SubGoalMet> sub_goals;
};

/// Success of one method on one task with one conditioning (or on a whole set: `task` empty).
struct Cell {
  std::string set, task, method, conditioning;
  int episodes = 0;
  int successes = 0;
  double mean_partial = 0;
  Interval wilson95;  ///< of the success rate
  /// A set's cell only: its tasks have unequal episodes (runs of several seed ranges combined),
  /// so its rate, and the Fisher tests of its set, weigh each task by its episodes.
  bool tasks_unequal = false;
};

/// Fisher's exact test of the reference method against a baseline on one set and conditioning.
struct Comparison {
  std::string set, conditioning, baseline;
  int reference_successes = 0, reference_episodes = 0;
  int baseline_successes = 0, baseline_episodes = 0;
  double p_value = 1;  ///< two-sided
};

/// One checkpoint's episodes of one set and conditioning: a training seed's part of a method's
/// set cell.
struct CheckpointCell {
  std::string set, method, conditioning, checkpoint;
  int episodes = 0;
  int successes = 0;
};

/// The reference method against a baseline over their checkpoints (training seeds) on one set and
/// conditioning: the exact Mann-Whitney test of the checkpoints' success rates. A checkpoint's
/// episodes are not independent trials of its method, so where training seeds differ this test,
/// not Fisher's over pooled episodes, says whether the methods do.
struct CheckpointComparison {
  std::string set, conditioning, baseline;
  std::vector<double> reference_rates, baseline_rates;  ///< per checkpoint, in checkpoint order
  double p_value = 1;     ///< two-sided
  double smallest_p = 1;  ///< the least the test can give with this many checkpoints
};

/// Of one method's episodes of a task of two or more sub-goals with one conditioning: how many
/// ended with each sub-goal met, how many with it done out of order, and how many with nothing
/// done. It tells which stages of a composite a policy does (the last only, say) where the
/// success rate is 0 either way.
struct SubGoalCell {
  std::string set, task, method, conditioning;
  std::vector<std::string> sub_goals;  ///< in the task's order
  std::vector<int> met;                ///< per sub-goal: episodes that ended with it met
  std::vector<int> out_of_order;       ///< per sub-goal: episodes that ended with it out of order
  int none = 0;                        ///< episodes that ended with no sub-goal met or out of order
  int episodes = 0;                    ///< those whose sub-goals are known
};

/// The evaluation table in the shape of the paper's: per task, method and conditioning; per set;
/// and the reference method against each baseline per set.
struct EvalTable {
  std::string reference;                   ///< the method the others are tested against
  std::vector<std::string> methods;        ///< in order of first appearance, reference first
  std::vector<std::string> conditionings;  ///< language before goal, those present only
  std::vector<Cell> tasks;                 ///< by set, task (first appearance), conditioning, method
  std::vector<Cell> sets;                  ///< by set, conditioning, method
  std::vector<Comparison> comparisons;     ///< by set, conditioning, baseline
  std::vector<SubGoalCell> sub_goals;      ///< in the order of `tasks`; multi-step tasks only
  /// by set, conditioning, method, checkpoint (first appearance)
  std::vector<CheckpointCell> checkpoints;
  /// by set, conditioning, baseline: where both methods have two or more checkpoints there
  std::vector<CheckpointComparison> checkpoint_comparisons;
};

/// Counts `outcomes` into the table. Methods without episodes in a set get no cell there;
/// a comparison needs both methods to have episodes in that set and conditioning. Sub-goal
/// cells count the outcomes whose sub-goals are known and named as the task's first such
/// outcome names them. Checkpoint comparisons need at most kMannWhitneyMaxValues checkpoints
/// of the two methods together.
EvalTable summarise(const std::vector<EpisodeOutcome>& outcomes,
                    const std::string& reference = "tra");

/// Markdown: one task table per conditioning (methods as columns: successes/episodes, rate,
/// Wilson 95% interval, mean partial success), the per-set aggregates, the Fisher tests, where a
/// method has two or more checkpoints in a set each checkpoint's successes there and the
/// checkpoint comparisons, and, where any are known, the sub-goals met (and done out of order)
/// per multi-step task and conditioning.
std::string to_markdown(const EvalTable& table);
/// The same numbers as JSON (rates in [0, 1]).
nlohmann::json to_json(const EvalTable& table);
/// A grouped bar chart of the per-set success rates with their Wilson intervals, one panel per
/// conditioning, as a standalone SVG document.
std::string to_svg(const EvalTable& table);

}  // namespace tra::station::eval
