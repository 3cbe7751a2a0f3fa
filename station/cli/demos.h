#pragma once

#include <cstdint>
#include <cstdio>
#include <filesystem>
#include <functional>
#include <optional>
#include <string>
#include <vector>

#include "sim/episodes/episode_file.h"
#include "sim/render/renderer.h"
#include "sim/scene/scene.h"
#include "sim/tasks/task.h"
#include "store/expert_recording.h"
#include "store/index.h"

namespace tra::station {

/// The tasks of one `station demos` run, from its --task or --tasks flag (exactly one given):
/// `task` is one task id; `tasks` is "training" (every single-step task of the scene, in the
/// task file's order) or a comma-separated list of ids. Throws std::invalid_argument naming the
/// flag for both or neither flag, an empty, repeated or unknown id, or a compositional task
/// ("task 'X' is compositional: compositional tasks never enter a training set") unless
/// `allow_compositional` (--allow-compositional: demonstrations for a ceiling run, whose
/// evaluations of those tasks then hold nothing out). "training" never takes compositional tasks.
std::vector<sim::Task> select_demo_tasks(const sim::Scene& scene,
                                         const std::optional<std::string>& task,
                                         const std::optional<std::string>& tasks,
                                         bool allow_compositional = false);

/// Parses the value of --noise: a standard deviation in metres, finite and >= 0. Throws
/// std::invalid_argument naming --noise for anything else.
double parse_noise_flag(const std::string& text);

/// What a `station demos` run records: for the t-th task, one expert episode from each of the
/// seeds first_seed + t seed_stride .. that + episodes_per_task - 1.
struct DemoPlan {
  /// Tasks of one scene.
  std::vector<sim::Task> tasks;
  int episodes_per_task = 10;
  std::uint64_t first_seed = 0;
  /// 0: every task gets the same seeds, so a seed's start layout is seen with every task. A
  /// stride of at least episodes_per_task gives each task layouts of its own, which is what
  /// a policy needs to generalise over layouts (policy/RESULTS.md). record_demos refuses a
  /// stride between 0 and episodes_per_task, whose seed ranges would partly overlap.
  std::uint64_t seed_stride = 0;
  /// Worker threads, each with its own World and (when frames are recorded) Renderer.
  int workers = 1;
  /// The engine the worlds simulate with; a resumed run counts only demos recorded with it.
  sim::Physics physics = sim::Physics::kMuJoCo;
  /// How each episode is recorded; empty cameras record no frames and create no renderer.
  ExpertRecordingOptions recording;
  sim::RendererOptions renderer;
  /// Go on with an interrupted run: skip the (task, seed) items of which the index already holds
  /// an expert demo of the scene, and count those in the returned totals. It takes the recording
  /// options to be the ones the folder was begun with.
  bool resume = false;
};

/// Episodes and successes so far, in total and per task (in the plan's task order).
struct DemoCounts {
  struct Task {
    std::string id;
    int episodes = 0;
    int successes = 0;
  };
  std::vector<Task> tasks;
  int episodes = 0;
  int successes = 0;
  /// Of `episodes`, those a resumed run found recorded already.
  int resumed = 0;
  /// The (task, seed) items whose simulation diverged before the expert could act (a layout
  /// the physics cannot settle): "task seed S: why", recorded as nothing and not counted.
  std::vector<std::string> diverged;
};

/// Called in record_demos' thread after an episode's file is written and indexed.
using DemoWritten =
    std::function<void(const sim::EpisodeSummary& episode, const std::filesystem::path& file,
                       const DemoCounts& so_far)>;

/// Records the plan's episodes into `index`'s folder and returns the counts. The (task, seed)
/// items are shared out among min(workers, items) worker threads; every episode is the same
/// whatever the number of workers, only the order in which they finish differs. Files are
/// written (sim::write_episode_file) and indexed in the calling thread only, in the order the
/// episodes finish, with `on_written` called after each. Failed expert episodes are recorded
/// too; one whose simulation diverges (sim::SimulationError, e.g. while its start settles) is
/// not, and is listed in DemoCounts::diverged while the run goes on. Throws std::invalid_argument for an empty plan, a task of another scene or fewer than
/// one episode or worker; an error in a worker (or in writing) stops the run and is rethrown
/// here once every worker has stopped, leaving the episodes written so far in place, for a run
/// with `resume` to go on from.
DemoCounts record_demos(const sim::Scene& scene, const DemoPlan& plan, EpisodeIndex& index,
                        const DemoWritten& on_written = {});

/// A progress bar for a run of `total` episodes: done/total, success rate so far, episodes per
/// second and the time left. With `in_place` (a terminal) one line is redrawn with '\r' after
/// every episode; otherwise a line is printed each time another ~5% of the episodes is done.
class DemoProgress final {
 public:
  DemoProgress(std::FILE* out, int total, bool in_place);
  /// Notes the counts after another finished episode and draws as described above. `resumed`
  /// of `done` were recorded before this run began; the rate and time left leave them out.
  void update(int done, int successes, int resumed = 0);
  /// Wipes an in-place bar so that other output can be written to the terminal; the next
  /// update() draws it again. Does nothing otherwise.
  void clear();
  /// Ends the bar: a last line with the totals and the elapsed time.
  void finish();
  /// The text of one bar (no '\r' or newline).
  static std::string line(int done, int total, int successes, double elapsed_s, int resumed = 0);

 private:
  std::FILE* out_;
  int total_;
  bool in_place_;
  int done_ = 0, successes_ = 0;
  int printed_twentieths_ = 0;  // 5% steps already printed when not in place
  bool drawn_ = false;
  double started_s_;
};

}  // namespace tra::station
