#pragma once

#include <functional>
#include <memory>
#include <string>

#include "sim/episodes/episode_file.h"
#include "store/index.h"
#include "store/review_video.h"
#include "store/store_health.h"

namespace tra::station {

/// Writes finished episodes off the simulation's hot path: for each, a browser-playable video
/// (write_episode_video: its review video, or the main camera's recorded frames), then the
/// episode file (complete or absent, never partial), then the index row, in that order, so a
/// crash at any moment loses at most the episodes still queued. A write that fails (a full disk)
/// leaves no partial or empty file: a video whose episode file could not be written is removed,
/// and an episode whose video failed is kept without one. `on_recorded` is called from the
/// recorder's thread after an episode is indexed, and `on_failed` with a message naming the
/// episode when it, or its video, could not be written; `store` (when given) hears of both.
/// Not copyable; the destructor writes what is queued, then joins.
class Recorder final {
 public:
  Recorder(EpisodeIndex& index, std::function<void(const sim::EpisodeSummary&)> on_recorded,
           std::function<void(const std::string& message)> on_failed, StoreHealth* store = nullptr);
  ~Recorder();
  Recorder(const Recorder&) = delete;
  Recorder& operator=(const Recorder&) = delete;

  /// Queues an episode and its review video (none: the video is made of its recorded frames)
  /// for writing; returns at once.
  void submit(sim::EpisodeRecord record, EpisodeVideo video = {});
  /// Episodes queued or being written.
  int pending() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace tra::station
