#pragma once
// Whether the recordings folder can take another episode, so that the station refuses to record
// into nothing and says so, and takes up recording again by itself once there is room.

#include <chrono>
#include <cstdint>
#include <filesystem>
#include <mutex>
#include <optional>
#include <string>

#include <nlohmann/json.hpp>

namespace tra::station {

/// The recordings folder's state: its free space (statvfs) against a floor, a small test write
/// (which a read-only or broken store fails), and the last episode that could not be written.
/// After a write that failed for lack of space (under twice the floor free, or ENOSPC/EDQUOT in
/// its message) the store stays unhealthy until an episode is written again or the free space
/// has grown by the floor since the failure (someone made room); after any other failure (a
/// locked index) it is healthy again as soon as the test write succeeds, with the failure kept
/// in `last_failure` until an episode is recorded. A check is cached for a second. Thread-safe.
class StoreHealth {
 public:
  struct Status {
    bool ok = true;
    std::uintmax_t free_bytes = 0;
    /// why the store cannot take an episode (empty when ok)
    std::string problem;
    /// the last write that failed, kept until one succeeds (empty: none)
    std::string last_failure;
  };

  StoreHealth(std::filesystem::path dir, std::uintmax_t min_free_bytes);

  /// The current state, at most a second old.
  Status check();
  /// An episode could not be written: `message` says which and why.
  void record_failure(const std::string& message);
  /// An episode was written.
  void record_success();

  std::uintmax_t min_free_bytes() const { return min_free_bytes_; }

 private:
  Status probe();

  std::filesystem::path dir_;
  std::uintmax_t min_free_bytes_;
  std::mutex mutex_;
  std::optional<Status> cached_;
  std::chrono::steady_clock::time_point checked_at_;
  std::string last_failure_;
  std::uintmax_t free_at_failure_ = 0;
  bool failure_was_space_ = false;
};

void to_json(nlohmann::json& j, const StoreHealth::Status& s);

/// "12.3 MB": a byte count for people.
std::string format_megabytes(std::uintmax_t bytes);

}  // namespace tra::station
