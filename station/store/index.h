#pragma once

#include <filesystem>
#include <memory>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "sim/episodes/episode_file.h"

namespace tra::station {

/// A person's judgement of an episode. Stored beside the automatic score, never over it.
struct HumanScore {
  std::string episode_id;
  /// "success", "partial" or "fail".
  std::string label;
  std::string note;
  /// Who scored: the viewer's name, or "cli".
  std::string scorer;
  /// UTC, ISO 8601 with milliseconds.
  std::string scored_at;
};

/// Which episodes list() returns; unset fields match everything. Newest first.
struct EpisodeFilter {
  /// `driver` is a driver's full name ("policy:tra-0042"), or "policy" for every policy.
  std::optional<std::string> scene, task, driver, kind;
  std::optional<bool> success;
  /// The latest human label: "success", "partial" or "fail", or "none" for episodes nobody
  /// has scored yet.
  std::optional<std::string> human;
  /// The `station eval` run the episode belongs to (EpisodeSummary::suite_run).
  std::optional<std::string> suite_run;
  /// The physics engine that simulated it (EpisodeSummary::physics): "mujoco" or "bullet".
  std::optional<std::string> physics;
  /// Text the episode's instruction contains, ignoring the case of ASCII letters ("Drawer"
  /// matches "open the drawer"); every character stands for itself (`%` and `_` included).
  std::optional<std::string> instruction;
  int limit = 1000;
  int offset = 0;
};

/// One indexed episode: its summary, its latest human score if any, and its file.
struct EpisodeRow {
  sim::EpisodeSummary summary;
  std::optional<HumanScore> human;
  std::filesystem::path file;
};

/// Success counts of one (scene, task, driver): automatic and human.
struct TaskDriverStats {
  std::string scene, task, driver;
  int episodes = 0;
  int successes = 0;
  double mean_partial = 0.0;
  int human_scored = 0;
  int human_successes = 0;
};

/// What opening or rebuilding the index did to bring it in line with the folder.
struct ReconcileReport {
  int indexed = 0;               ///< complete episode files added to the index
  int removed = 0;               ///< rows whose file is gone
  int temporaries_deleted = 0;   ///< leftovers of writes interrupted by a crash
  std::vector<std::string> unreadable;  ///< files that are not valid episodes, with the reason
  /// When index.sqlite was corrupt: what was wrong and where the bad file was moved (the index
  /// was then rebuilt from the files). Empty otherwise.
  std::string database_recovered;
};

/// The episode store: a folder of episode files (`<id>.h5`, written by
/// sim::write_episode_file, with `<id>.mp4` videos and `<id>.scores.jsonl` human scores beside
/// them) and an SQLite index over it (`index.sqlite`, WAL). The files are the truth; the index
/// can always be rebuilt from them.
///
/// Thread-safe: one connection behind a mutex, so the recorder may add while the server lists.
/// Not copyable or movable.
class EpisodeIndex final {
 public:
  /// Opens (creating when needed) the folder and its index, then reconciles: indexes complete
  /// episode files that are missing from it (e.g. written just before a crash) or changed since
  /// they were indexed, drops rows whose file is gone, recovers human scores that reached their
  /// file but not the index, and deletes temporary files (`.*.tmp`) of interrupted writes: those
  /// untouched for a minute, as a younger one may be a write in progress in another process. A
  /// corrupt index database is moved aside and rebuilt from the files. Throws std::runtime_error
  /// naming the folder when it cannot be used.
  explicit EpisodeIndex(std::filesystem::path dir);
  ~EpisodeIndex();
  EpisodeIndex(const EpisodeIndex&) = delete;
  EpisodeIndex& operator=(const EpisodeIndex&) = delete;

  const std::filesystem::path& dir() const;
  /// What the constructor's reconciliation did.
  const ReconcileReport& opened_report() const;

  /// Throws sim::InputError unless `id` is a valid episode id; returns `<dir>/<id>.h5`.
  std::filesystem::path episode_path(std::string_view id) const;
  std::filesystem::path video_path(std::string_view id) const;

  /// Indexes an episode whose file is already in place (replacing a row with the same id).
  /// Throws sim::InputError for an invalid id or a missing file.
  void add(const sim::EpisodeSummary& summary);
  /// Throws sim::InputError for a negative limit or offset.
  std::vector<EpisodeRow> list(const EpisodeFilter& filter = {}) const;
  /// The row of `id`, or nullopt when no such episode is indexed (an invalid id included).
  std::optional<EpisodeRow> find(std::string_view id) const;

  /// Records a human score: appended (and flushed to disk) to the episode's scores file, then
  /// indexed. Throws sim::InputError for an invalid or unknown episode id, a label other than
  /// success, partial or fail, a note over 2000 bytes, a scorer over 200 bytes, or text that is
  /// not UTF-8.
  HumanScore add_human_score(std::string_view id, std::string_view label, std::string_view note,
                             std::string_view scorer);
  /// Every human score of an episode, oldest first (none for an unknown id); throws
  /// sim::InputError for an invalid id.
  std::vector<HumanScore> human_scores(std::string_view id) const;

  /// Automatic and human success per (scene, task, driver) of the scored episodes (an
  /// unscored one has no automatic score to count), sorted by those keys.
  std::vector<TaskDriverStats> stats() const;

  /// Brings the index in line with the folder as the constructor does (episode files added,
  /// changed or gone since, e.g. recorded by another process such as `station eval`).
  ReconcileReport reconcile();
  /// Drops every row and indexes the folder's files again (episodes and human scores).
  ReconcileReport rebuild();

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace tra::station
