#include "store/rescore.h"

#include <chrono>
#include <cstdio>
#include <fstream>

#include <nlohmann/json.hpp>
#include <unistd.h>

#include "sim/base/error.h"
#include "sim/tasks/progress_json.h"
#include "store/records.h"

namespace tra::station {

namespace fs = std::filesystem;

Rescore rescore_episode(const sim::EpisodeRecord& record, const sim::Task& task,
                        sim::World& world) {
  const sim::EpisodeSummary& s = record.summary;
  if (record.states.empty()) throw sim::InputError("episode '" + s.id + "': no saved states");
  Rescore result;
  try {
    world.restore_state(record.states.front());
  } catch (const sim::InputError& e) {
    throw sim::InputError("episode '" + s.id + "': " + e.what());
  }
  sim::TaskMonitor monitor(task, world);
  for (std::size_t i = 0; i < record.states.size(); ++i) {
    if (i > 0) world.restore_state(record.states[i]);
    result.progress = monitor.update(world);
    if (result.progress.success && !result.first_success_state) {
      result.first_success_state = static_cast<int>(i);
    }
  }
  result.rescored_at = sim::format_utc_timestamp(std::chrono::system_clock::now());
  return result;
}

fs::path rescore_path(const fs::path& dir, std::string_view id) {
  if (!sim::is_valid_episode_id(id)) {
    throw sim::InputError("episode id '" + std::string(id) +
                          "': not 1 to 64 characters of [A-Za-z0-9_-]");
  }
  return dir / (std::string(id) + ".rescore.json");
}

void write_rescore(const fs::path& dir, std::string_view id, const Rescore& rescore) {
  const fs::path path = rescore_path(dir, id);
  const nlohmann::json j = {
      {"predicate_version", rescore.predicate_version},
      {"progress", rescore.progress},
      {"first_success_state", rescore.first_success_state ? nlohmann::json(*rescore.first_success_state)
                                                          : nlohmann::json(nullptr)},
      {"rescored_at", rescore.rescored_at}};
  try {
    write_file_atomically(path, j.dump(1) + "\n");
  } catch (const std::runtime_error& e) {
    throw sim::InputError(e.what());
  }
}

std::optional<Rescore> read_rescore(const fs::path& dir, std::string_view id) {
  const fs::path path = rescore_path(dir, id);
  std::ifstream in(path);
  if (!in) return std::nullopt;
  try {
    const nlohmann::json j = nlohmann::json::parse(in);
    Rescore r;
    r.predicate_version = j.at("predicate_version").get<int>();
    if (r.predicate_version < 1) throw std::invalid_argument("'predicate_version' must be >= 1");
    r.progress = j.at("progress").get<sim::TaskProgress>();
    if (!j.at("first_success_state").is_null()) {
      r.first_success_state = j.at("first_success_state").get<int>();
    }
    r.rescored_at = j.at("rescored_at").get<std::string>();
    return r;
  } catch (const std::exception& e) {
    throw sim::InputError(path.string() + ": malformed rescore: " + e.what());
  }
}

void apply_rescore(sim::EpisodeSummary& summary, const Rescore& rescore) {
  const int recorded = summary.recorded_score ? summary.recorded_score->predicate_version
                                              : summary.predicate_version;
  if (rescore.predicate_version < recorded) return;
  if (!summary.recorded_score) {
    summary.recorded_score = sim::EpisodeSummary::RecordedScore{summary.predicate_version,
                                                                summary.progress};
  }
  summary.progress = rescore.progress;
  summary.predicate_version = rescore.predicate_version;
}

}  // namespace tra::station
