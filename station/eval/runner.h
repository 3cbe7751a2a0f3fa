#pragma once

#include <filesystem>
#include <map>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "eval/plan.h"
#include "eval/table.h"
#include "sim/renderer.h"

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

/// How a worker records: `video` "policy" stores both cameras' frames at 128 x 128 with every
/// episode, as the live station does; "none" stores the trajectory only.
struct WorkerOptions {
  std::string video = "policy";
  sim::RendererOptions renderer;
};

/// Throws std::invalid_argument naming --video unless it is "policy" or "none".
void check_worker_options(const WorkerOptions& options);

/// A run's folder: run.json (the request), episodes/ (one file per episode), results/ (one
/// JSON-lines file per worker) and the tables written at the end.
struct RunFolder {
  std::filesystem::path root;
  std::filesystem::path request() const { return root / "run.json"; }
  std::filesystem::path episodes() const { return root / "episodes"; }
  std::filesystem::path results() const { return root / "results"; }
  std::filesystem::path worker_results(int worker) const;
  std::filesystem::path worker_log(int worker) const;
};

/// Runs worker `worker`'s share of the plan (the groups g with g % workers == worker) that
/// `done` lacks, in plan order (first cutting off an unfinished last row of its results file,
/// as a killed worker leaves one): each episode recorded into the run's episodes/ (kind `eval`,
/// driver `policy:<id>`, its conditioning and instruction; goal conditioning with the goal's
/// image) and its row appended to the worker's results file as soon as it ends. Goal states come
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

nlohmann::json row_json(const EpisodeRow& row);
EpisodeRow row_from_json(const nlohmann::json& j);

}  // namespace tra::station::eval
