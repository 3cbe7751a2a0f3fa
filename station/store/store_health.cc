#include "store/store_health.h"

#include <fcntl.h>
#include <sys/statvfs.h>
#include <unistd.h>

#include <array>
#include <cerrno>
#include <cstdio>
#include <cstring>

namespace tra::station {

namespace fs = std::filesystem;

namespace {

constexpr auto kCacheFor = std::chrono::seconds(1);
constexpr std::size_t kProbeBytes = 4096;

// writes and syncs a small file in `dir` and removes it; the error, or empty
std::string test_write(const fs::path& dir) {
  const fs::path probe = dir / ".store-probe.tmp";
  const int fd = ::open(probe.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);
  if (fd < 0) return "cannot create a file in " + dir.string() + ": " + std::strerror(errno);
  static const std::array<char, kProbeBytes> zeros{};
  std::string error;
  if (::write(fd, zeros.data(), zeros.size()) != static_cast<ssize_t>(zeros.size()) ||
      ::fsync(fd) != 0) {
    error = "cannot write to " + dir.string() + ": " + std::strerror(errno);
  }
  ::close(fd);
  ::unlink(probe.c_str());
  return error;
}

// the bytes an unprivileged writer may still use on the filesystem of `dir`; nullopt when
// statvfs fails
std::optional<std::uintmax_t> free_bytes_of(const fs::path& dir) {
  struct statvfs fs_stats {};
  if (::statvfs(dir.c_str(), &fs_stats) != 0) return std::nullopt;
  return static_cast<std::uintmax_t>(fs_stats.f_bavail) * fs_stats.f_frsize;
}

}  // namespace

std::string format_megabytes(std::uintmax_t bytes) {
  char text[32];
  std::snprintf(text, sizeof text, "%.1f MB", static_cast<double>(bytes) / 1e6);
  return text;
}

StoreHealth::StoreHealth(fs::path dir, std::uintmax_t min_free_bytes)
    : dir_(std::move(dir)), min_free_bytes_(min_free_bytes) {}

StoreHealth::Status StoreHealth::check() {
  std::lock_guard lock(mutex_);
  const auto now = std::chrono::steady_clock::now();
  if (!cached_ || now - checked_at_ >= kCacheFor) {
    cached_ = probe();
    checked_at_ = now;
  }
  return *cached_;
}

StoreHealth::Status StoreHealth::probe() {
  Status s;
  s.last_failure = last_failure_;
  const auto available = free_bytes_of(dir_);
  if (!available) {
    s.ok = false;
    s.problem = "cannot read the free space of " + dir_.string() + ": " + std::strerror(errno);
    return s;
  }
  s.free_bytes = *available;
  if (s.free_bytes < min_free_bytes_) {
    s.ok = false;
    s.problem = "the recordings folder " + dir_.string() + " has " + format_megabytes(s.free_bytes) +
                " free, under the " + format_megabytes(min_free_bytes_) +
                " an episode needs (--min-free-mb)";
    return s;
  }
  if (!last_failure_.empty() && failure_was_space_ &&
      s.free_bytes < free_at_failure_ + min_free_bytes_) {
    s.ok = false;
    s.problem = "the last episode could not be written (" + last_failure_ +
                "), and no room has been made since";
    return s;
  }
  if (const std::string error = test_write(dir_); !error.empty()) {
    s.ok = false;
    s.problem = error;
    return s;
  }
  // a failure with room to spare (a locked index, a passing I/O error) does not block
  // recording for good: once the folder takes a write again, episodes may start, and the last
  // failure stays in the status until one is recorded
  return s;
}

void StoreHealth::record_failure(const std::string& message) {
  std::lock_guard lock(mutex_);
  last_failure_ = message;
  free_at_failure_ = free_bytes_of(dir_).value_or(0);
  // with less than twice the floor free, the disk filling up is the likely cause
  failure_was_space_ = free_at_failure_ < 2 * min_free_bytes_ ||
                       message.find("No space left") != std::string::npos ||
                       message.find("Disk quota") != std::string::npos;
  cached_.reset();
}

void StoreHealth::record_success() {
  std::lock_guard lock(mutex_);
  if (last_failure_.empty()) return;
  last_failure_.clear();
  cached_.reset();
}

void to_json(nlohmann::json& j, const StoreHealth::Status& s) {
  j = {{"ok", s.ok},
       {"free_bytes", s.free_bytes},
       {"problem", s.problem.empty() ? nlohmann::json(nullptr) : nlohmann::json(s.problem)},
       {"last_failure", s.last_failure.empty() ? nlohmann::json(nullptr) : nlohmann::json(s.last_failure)}};
}

}  // namespace tra::station
