#pragma once

#include <filesystem>
#include <memory>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include <nlohmann/json.hpp>

namespace tra::station {

/// Writes `text` to `path` through a temporary file beside it (`.<name>.tmp`, which the
/// episode index deletes when a crash leaves one), flushed to disk and renamed over `path`, so
/// that a reader sees the old content or the new, never part of it. Throws std::runtime_error
/// naming the file.
void write_file_atomically(const std::filesystem::path& path, std::string_view text);

/// Records of one kind that the station keeps beside its episodes (evaluation jobs, arena
/// comparisons), each a JSON object with a string "id". Each lives in its own file,
/// `<store>/<kind>/<id>.json`, written to a temporary name, flushed and renamed, so a crash
/// keeps either the old record or the new one; and it is mirrored in the episode index
/// database (`<store>/index.sqlite`, table `records`), where listing them is one query. As
/// with episodes, the files are the truth: opening the store indexes every file the table
/// lacks or holds differently, and drops rows whose file is gone, so the records survive an
/// index that was rebuilt or moved aside.
///
/// Thread-safe (one connection behind a mutex); other processes may use the same database.
class RecordStore final {
 public:
  /// Opens (creating when needed) `<store>/<kind>/` and the table, then reconciles them. Throws
  /// std::invalid_argument for a kind that is not a plain name, std::runtime_error naming the
  /// folder or database when they cannot be used. A record file that is not a JSON object with
  /// its own id is left out, and named in unreadable().
  RecordStore(const std::filesystem::path& store, std::string kind);
  ~RecordStore();
  RecordStore(const RecordStore&) = delete;
  RecordStore& operator=(const RecordStore&) = delete;

  /// Writes the record (replacing one with the same id): the file first, then the table. Throws
  /// std::invalid_argument unless it is an object whose "id" is a valid id (1 to 64 of
  /// [A-Za-z0-9_-]); std::runtime_error when the file cannot be written.
  void put(const nlohmann::json& record);
  /// The record of `id`, or nullopt.
  std::optional<nlohmann::json> get(std::string_view id) const;
  /// Every record, ordered by id.
  std::vector<nlohmann::json> all() const;
  /// `prefix` followed by six digits, one more than the largest such id so far ("job-000007").
  std::string next_id(std::string_view prefix) const;

  /// The record files the last reconciliation could not read, each with the reason.
  const std::vector<std::string>& unreadable() const;
  /// `<store>/<kind>`: where the record files are, and where a record may keep a folder of its own.
  const std::filesystem::path& folder() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace tra::station
