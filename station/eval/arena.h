#pragma once

#include <filesystem>
#include <functional>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "eval/jobs.h"

namespace tra::station::eval {

struct ArenaOptions {
  /// The episode store: comparisons are `<store>/arena/<id>.json` (store/records.h), each one's
  /// `station eval` run folder `<store>/arena/<id>/`, and both episodes are recorded into the
  /// store as ordinary episodes.
  std::filesystem::path store;
  /// The `station` binary (this process's own by default).
  std::filesystem::path station;
  /// What each episode stores: "hq" by default, the review video a person judges from.
  std::string video = "hq";
  /// Called on the arena's thread with a comparison's record (as shown(), hidden until judged)
  /// after every change.
  std::function<void(const nlohmann::json& comparison)> on_change;
  /// Called when a comparison's episodes are on disk, so that the store's index picks them up.
  std::function<void()> on_recorded;
};

/// Blind pairwise comparisons (after RoboArena), with what no real-robot arena has: both
/// policies start from exactly the same state. An evaluator asks for a scene, a task and either
/// a sentence or the task's goal; the arena draws two of the scene's policies that take that
/// conditioning, those with the fewest comparisons first, and assigns them to "A" and "B" at
/// random. It runs A, then B, as one `station eval` run of one seed (the same reset: seed,
/// staged start and arm pose), then waits for the evaluator's verdict: a score 0 to 100 for each
/// and a preference A, B or tie, with a note.
///
/// A comparison's record: `id` ("cmp-000001"), `state` (running -> ready -> judged, or failed),
/// `scene`, `task`, `conditioning`, `instruction`, `seed`, `evaluator`, `created_at`,
/// `episodes` {A, B}, `automatic` {A, B: {success, partial}}, `assignment` {A, B: policy ids},
/// `verdict` {score_a, score_b, preference, note, evaluator, judged_at}, `error`.
/// shown() leaves `assignment` and `episodes` out until the verdict, so that a page cannot show
/// them.
/// Thread-safe; comparisons run one at a time.
class Arena final {
 public:
  explicit Arena(ArenaOptions options);
  /// Stops a running comparison's processes (it is marked failed when the arena opens again).
  ~Arena();
  Arena(const Arena&) = delete;
  Arena& operator=(const Arena&) = delete;

  /// Draws the pair and starts the comparison; returns its record as shown(). `request`:
  /// `scene`, `task`, `conditioning` ("language", the default, or "goal"), `instruction`
  /// (language: what A and B are told; the task's own by default), `seed` (a random one from
  /// 3000000 by default), `evaluator`. Throws std::invalid_argument naming what is wrong: an
  /// unknown field, scene or task, fewer than two policies of the scene that take the
  /// conditioning, or a comparison already running.
  nlohmann::json start(const nlohmann::json& request, const std::vector<StationPolicy>& policies);
  /// Records the verdict of a ready comparison (`score_a`, `score_b`: integers 0 to 100;
  /// `preference`: "A", "B" or "tie"; `note` up to 2000 bytes; `evaluator`) and returns the
  /// record with its assignment. nullopt for an unknown id; std::invalid_argument naming what
  /// is wrong, or for a comparison that is not ready.
  std::optional<nlohmann::json> judge(const std::string& id, const nlohmann::json& verdict);
  /// Every comparison, newest first, as shown().
  std::vector<nlohmann::json> list() const;
  std::optional<nlohmann::json> find(const std::string& id) const;

  /// The leaderboard of the judged comparisons: per scene and overall, Bradley-Terry with ties
  /// (leaderboard.h) with standard errors and 95% intervals, the number of comparisons, the
  /// automatic success rate of the policy's arena episodes and its mean human score. `scene`
  /// empty: every scene.
  nlohmann::json leaderboard(const std::string& scene = "") const;

  /// The episode id of side `label` ("A" or "B") of a comparison whose episodes have run, for
  /// serving its video without showing the id (which names the policy); nullopt otherwise.
  std::optional<std::string> episode_of(const std::string& id, const std::string& label) const;

  /// A comparison's record as the API shows it: without the assignment, nor the episode ids that
  /// name the policies, until it is judged.
  static nlohmann::json shown(const nlohmann::json& comparison);

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

/// The leaderboard of comparison records as an Arena keeps them (`<store>/arena`, read with a
/// RecordStore), for a reader that runs no arena: `station leaderboard`.
nlohmann::json arena_leaderboard(const std::vector<nlohmann::json>& comparisons, const std::string& scene = "");

/// The leaderboard's JSON (Arena::leaderboard) as Markdown tables, one per scene and one overall.
std::string leaderboard_markdown(const nlohmann::json& leaderboard);

}  // namespace tra::station::eval
