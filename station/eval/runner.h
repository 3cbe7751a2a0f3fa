#pragma once

#include <filesystem>
#include <map>
#include <string>
#include <utility>
#include <vector>

#include <nlohmann/json.hpp>

#include "eval/plan.h"
#include "eval/table.h"
#include "sim/render/renderer.h"

namespace tra::station::eval {

/// What one evaluated episode came to, as a worker appends it to the run's results.
struct EpisodeRow {
  int index = 0;  ///< PlannedEpisode::index
  bool success = false;
  double partial = 0;
  int steps = 0;
  std::string episode_id;  ///< its recording in the run's episodes/ folder
  std::string error;       ///< a simulation error that ended it early
  /// Goal conditioning: whether the scripted expert's end state, the goal, met the task itself.
  bool goal_met = true;
  double wall_s = 0;
};

/// How a worker records each episode: `video` "policy" stores both cameras' frames at
/// 128 x 128 in the episode file and makes its video of the over_shoulder frames at the control
/// rate; "hq" stores the same frames and makes the video a person scores from (review_video.h:
/// 320 x 240 at 15 fps, rendered from the physics substeps), as the live station does; "none"
/// stores the trajectory only, without frames or video.
struct WorkerOptions {
  std::string video = "policy";
  sim::RendererOptions renderer;
};

/// Throws std::invalid_argument naming --video unless it is "policy", "hq" or "none".
void check_worker_options(const WorkerOptions& options);

/// A run's folder: run.json (the request), results/ (one JSON-lines file per worker), logs/,
/// the tables written at the end; and the episode store its episodes are recorded into
/// (`recordings`, by default its episodes/ folder; station/index.h).
struct RunFolder {
  explicit RunFolder(std::filesystem::path run, std::filesystem::path store = {})
      : root(std::move(run)), recordings(std::move(store)) {}
  std::filesystem::path root;
  std::filesystem::path recordings;  ///< empty: root / "episodes"
  std::filesystem::path request() const { return root / "run.json"; }
  std::filesystem::path episodes() const { return recordings.empty() ? root / "episodes" : recordings; }
  std::filesystem::path results() const { return root / "results"; }
  std::filesystem::path worker_results(int worker) const;
  std::filesystem::path worker_log(int worker) const;
};

/// Runs worker `worker`'s share of the request's shard of the plan (of the shard's groups in
/// plan order, those whose place k in that order has k % workers == worker) that
/// `done` lacks, in plan order (first cutting off an unfinished last row of its results file,
/// as a killed worker leaves one): each episode recorded into the run's episode store as a file
/// and a video (kind `eval`, driver `policy:<id>`, its conditioning, instruction and suite run;
/// goal conditioning with the goal's image; not yet indexed: the store's index picks the files
/// up when it is next opened) and its row appended to the worker's results file as soon as it ends. Goal states come
/// from the scripted expert completing the task from the episode's seed. Throws what the
/// policy, the world or the file system throws; rows written stay written.
void run_worker(const EvalPlan& plan, const RunFolder& folder, int worker, int workers,
                const std::map<int, EpisodeRow>& done, const WorkerOptions& options = {});

/// Every row in the run's results files, by plan index (a later row for an index wins). A
/// truncated last line, as a killed worker leaves, is skipped; any other bad line is an
/// std::invalid_argument naming the file and line.
std::map<int, EpisodeRow> read_rows(const RunFolder& folder);

/// The rows as the table counts them.
std::vector<EpisodeOutcome> outcomes_of(const EvalPlan& plan, const std::map<int, EpisodeRow>& rows);

/// Where a run's table is kept in its episode store for the Episodes page's suite view:
/// `<store>/suites/<run_id>.json` (the table's JSON with the request, the checkpoints, every
/// outcome and the Markdown), with the chart beside it as `.svg`.
std::filesystem::path suite_table_path(const std::filesystem::path& store, const std::string& run_id);

nlohmann::json outcome_json(const EpisodeOutcome& outcome);
nlohmann::json row_json(const EpisodeRow& row);
EpisodeRow row_from_json(const nlohmann::json& j);

}  // namespace tra::station::eval
