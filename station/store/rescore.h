#pragma once

#include <filesystem>
#include <optional>
#include <string>

#include "sim/episodes/episode_file.h"
#include "sim/physics/world.h"

namespace tra::station {

/// An automatic score recomputed from a recorded episode's saved states with the predicates of
/// this build. Stored beside the episode as `<id>.rescore.json`, never over the score the
/// episode file holds.
struct Rescore {
  int predicate_version = sim::kPredicateVersion;
  sim::TaskProgress progress;
  /// The first state (0 .. steps) in which the task had succeeded, if any.
  std::optional<int> first_success_state;
  /// UTC, ISO 8601 with milliseconds.
  std::string rescored_at;
};

/// Restores every saved state of `record` into `world` (of the record's scene) in order and
/// watches them with a TaskMonitor of `task`, as the episode's own monitor would have today.
/// Throws sim::InputError naming the episode when a state does not fit the world.
Rescore rescore_episode(const sim::EpisodeRecord& record, const sim::Task& task,
                        sim::World& world);

/// `<dir>/<id>.rescore.json`; throws sim::InputError for an invalid id.
std::filesystem::path rescore_path(const std::filesystem::path& dir, std::string_view id);

/// Writes the rescore to a temporary file beside its path, flushed, then renamed onto it.
/// Throws sim::InputError naming the path when it cannot be written.
void write_rescore(const std::filesystem::path& dir, std::string_view id, const Rescore& rescore);

/// The stored rescore of an episode, or nullopt when there is none; throws sim::InputError
/// naming the file when it is malformed.
std::optional<Rescore> read_rescore(const std::filesystem::path& dir, std::string_view id);

/// Makes a rescore the summary's automatic score, keeping the recorded one in
/// `summary.recorded_score`. A rescore by older predicates than the file's score is ignored.
void apply_rescore(sim::EpisodeSummary& summary, const Rescore& rescore);

}  // namespace tra::station
