#pragma once

#include <cstdint>
#include <filesystem>
#include <map>
#include <random>
#include <string>
#include <utility>
#include <vector>

#include "policy/observation.h"
#include "policy/vocabulary.h"

namespace tra::policy {

/// Which recorded episodes a Dataset takes; an empty field matches everything.
struct DatasetFilter {
  std::string scene;
  std::vector<std::string> tasks;
  std::string kind;    ///< "demo", "eval"
  std::string driver;  ///< "expert", "teleop", "policy:<id>"
  /// Episodes the automatic score calls failed are skipped unless this is set.
  bool include_failed = false;
  /// Compositional tasks are skipped unless this is set: a ceiling run, whose evaluations of
  /// those tasks then hold nothing out.
  bool include_compositional = false;
};

/// What loading skipped, and why, beside what it took.
struct DatasetReport {
  int files = 0;          ///< episodes looked at (each demo of an exported dataset file counts)
  int episodes = 0;       ///< taken
  int filtered_out = 0;   ///< not matching the filter
  int failed = 0;         ///< skipped as failed
  int compositional = 0;  ///< skipped: compositional tasks never enter a training set
  int compositional_taken = 0;  ///< taken with DatasetFilter::include_compositional
  std::vector<std::string> unreadable;  ///< "file: why"
};

/// One recorded episode as a policy learns from it: T actions and T + 1 observations.
struct DatasetEpisode {
  std::string id, task;
  int task_index = 0;  ///< into Dataset::tasks()
  int steps = 0;
  std::vector<float> observations;  ///< (T + 1) x observation_size, unnormalised
  /// pixels mode: (T + 1) over_shoulder images of image_size x image_size RGB bytes
  std::vector<std::uint8_t> images;
  std::vector<float> actions;       ///< T x 7, as recorded
  /// Into Dataset::instructions(): the recorded instruction and its task's paraphrases.
  std::vector<int> instructions;
  /// The tasks whose goals its start set up (a staged start), as the episode file records them.
  std::vector<std::string> staged_tasks;
};

/// Two demonstrations where the first ends as the second starts (Dataset::stitch): read one
/// after the other, they are a demonstration of a two-stage task.
struct StitchJoin {
  int first = 0, second = 0;  ///< into Dataset::episodes()
  int task = 0;               ///< into Dataset::tasks(): the composite task "FIRST+SECOND"
};

/// Mean and standard deviation per dimension (std floored so that a constant dimension
/// normalises to 0, not to infinity).
struct Normalisation {
  std::vector<float> mean, std;
};

/// How a Dataset sees each step.
struct ObservationSpec {
  ObservationMode mode = ObservationMode::kState;
  /// pixels: the side frames are averaged down to (TrainConfig::image_size)
  int image_size = 64;
};

/// Demonstrations of one scene loaded once into memory: every step's action and observation.
/// In state mode the observation is a StateObservation (episodes recorded before object states
/// were stored get them derived from their saved states); in pixels mode it is the proprio (7)
/// beside the over_shoulder frame averaged down to image_size (a 64 x 64 frame is 12 KB, so
/// a few thousand demonstrations fit in memory as bytes).
class Dataset final {
 public:
  /// Loads every episode (*.h5) in the folders, or the files, of `sources` that the filter
  /// takes: episode files as the station records them and dataset files as `station export`
  /// writes them (every demo in one file), alike. Throws std::invalid_argument naming the source that does not exist, or when nothing
  /// matched (listing what was skipped and why), or when the episodes are of several scenes.
  /// In pixels mode an episode without over_shoulder frames (recorded with --no-frames) is
  /// unreadable, and the report says why.
  static Dataset load(const std::vector<std::filesystem::path>& sources,
                      const DatasetFilter& filter = {}, const ObservationSpec& spec = {});
  /// A dataset of given episodes (tests, splits); `tasks` and `instructions` as the accessors;
  /// `image_size` 0 for state mode.
  Dataset(std::string scene, int observation_size, std::vector<DatasetEpisode> episodes,
          std::vector<std::string> tasks, std::vector<std::string> instructions,
          int image_size = 0);

  const std::string& scene() const { return scene_; }
  int observation_size() const { return observation_size_; }
  /// The side of the episodes' images, 0 in state mode.
  int image_size() const { return image_size_; }
  /// pixels mode: the side of the recorded frames the images were averaged from.
  int frame_size() const { return frame_size_; }
  ObservationMode mode() const {
    return image_size_ > 0 ? ObservationMode::kPixels : ObservationMode::kState;
  }
  const std::vector<DatasetEpisode>& episodes() const { return episodes_; }
  /// Task ids, sorted.
  const std::vector<std::string>& tasks() const { return tasks_; }
  /// Every distinct instruction and paraphrase.
  const std::vector<std::string>& instructions() const { return instructions_; }
  const DatasetReport& report() const { return report_; }
  /// Steps (actions) in all.
  long long steps() const;

  /// Statistics of the observations over every step.
  Normalisation observation_normalisation() const;
  /// Statistics of the six motion components of the actions (the gripper is binarised, not
  /// normalised).
  Normalisation action_normalisation() const;
  /// A word vocabulary of the instructions.
  Vocabulary vocabulary() const;
  /// Sixteen hex digits that change with the scene, the observation, the episodes' ids and
  /// their lengths.
  std::string fingerprint() const;

  /// Finds the pairs of episodes of different tasks where one ends as the other starts: the
  /// second's staged goals are the first's and the first's own task (what each episode file
  /// records of its start; the expert keeps the goals it was staged with). Each pair of tasks
  /// so joined becomes a composite task "A+B" with sentences made from both instructions
  /// ("A and then B", "A, then B", "first A, then B"), added to tasks() and instructions().
  /// Returns the joins (also kept, for BatchSampler); call once, after any split.
  const std::vector<StitchJoin>& stitch();
  const std::vector<StitchJoin>& joins() const { return joins_; }
  /// Into instructions(): the sentences of a composite task that stitch() made; empty for
  /// another task.
  const std::vector<int>& composite_instructions(int task) const;

  /// The episodes split in two by a seeded shuffle: about `fraction` of each task's episodes
  /// (at least one where a task has two or more) go to the second.
  std::pair<Dataset, Dataset> split(double fraction, std::uint64_t seed) const;

 private:
  std::string scene_;
  int observation_size_ = 0;
  int image_size_ = 0;
  int frame_size_ = 0;
  std::vector<DatasetEpisode> episodes_;
  std::vector<std::string> tasks_, instructions_;
  std::vector<StitchJoin> joins_;
  std::map<int, std::vector<int>> composite_instructions_;
  DatasetReport report_;
};

/// How batches are drawn: METHOD.md's recipe.
struct SamplerOptions {
  int batch_size = 128;
  /// Discount of the future offset: k ~ Geom(1 - gamma), k >= 1, mean 1 / (1 - gamma).
  double gamma = 0.95;
  /// Elements drawn from each episode in a batch: with more than one, an episode's other
  /// times are negatives of the temporal term (so unmoved objects cannot identify the
  /// future), while the task term masks pairs of the same task.
  int per_episode = 2;
  std::uint64_t seed = 0;
  /// Whether batches carry s_t+1 (only awr's advantage reads it); without, next_observations
  /// and next_images stay empty.
  bool next_observations = true;
  /// The share of rows drawn from a stitched pair (Dataset::joins): s_t and a_t of the first
  /// demonstration, the future and the goal from the two read one after the other (the
  /// second's final state), a composite sentence and task. 0 (or no joins): none.
  double stitch = 0.0;
};

/// One batch, flat row-major arrays of `size` rows.
struct Batch {
  int size = 0;
  int observation_size = 0;
  std::vector<float> observations;       ///< s_t
  std::vector<float> next_observations;  ///< s_t+1 (empty unless SamplerOptions asks for it)
  std::vector<float> futures;            ///< s_min(t + k, T)
  std::vector<float> goals;              ///< s_T, the episode's final observation
  std::vector<float> actions;            ///< a_t, 7 each, as recorded
  /// pixels mode (image_size > 0): the images of the same four, image_size^2 x 3 bytes each
  int image_size = 0;
  std::vector<std::uint8_t> images, next_images, future_images, goal_images;
  std::vector<int> instructions;         ///< into Dataset::instructions()
  std::vector<int> episodes, tasks, times, offsets;
  int stitched = 0;  ///< rows drawn from a stitched pair
  /// rows whose temporal positive is their episode's last state (t + k clipped to T, or reaching
  /// it): what the temporal term then learns is mostly which task it is
  int positives_at_last_state = 0;
};

/// The share of BatchSampler's temporal positives that are their episode's last state, as
/// expected over its draws: episodes of at least one step drawn uniformly, t uniform in [0, T),
/// k ~ Geom(1 - gamma) on {1, 2, ...}, so (1 - gamma^T) / ((1 - gamma) T) per episode. 0 for a
/// dataset without such episodes.
double expected_share_of_positives_at_last_state(const Dataset& data, double gamma);

/// Whether one task's demonstrations end where another's start, by the arm: chaining two clauses
/// asks the second to begin where the first left the arm.
struct StageGap {
  /// Mean distance (m) from the end-effector at an episode's last state to the mean start of
  /// each other task's episodes; 0 where they meet.
  double arm_end_to_next_start_m = 0.0;
  /// Mean distance (m) of an episode's start from its own task's mean start: how varied the
  /// starts are that the demonstrations cover.
  double arm_start_spread_m = 0.0;
  int tasks = 0;
};
/// The gap over a dataset's episodes (its first three observation values are the end-effector
/// position, in both modes); zeros with fewer than two tasks.
StageGap stage_gap(const Dataset& data);

/// Draws batches from a dataset, reproducibly for a seed.
class BatchSampler final {
 public:
  BatchSampler(const Dataset& dataset, SamplerOptions options);
  Batch next();
  /// One draw of k ~ Geom(1 - gamma) on {1, 2, ...}.
  static int geometric_offset(std::mt19937_64& rng, double gamma);

 private:
  // row `row` of `b` from the two demonstrations of `join`, read one after the other
  void add_stitched_row(Batch& b, int row, const StitchJoin& join);

  const Dataset& dataset_;
  SamplerOptions options_;
  std::mt19937_64 rng_;
};

}  // namespace tra::policy
