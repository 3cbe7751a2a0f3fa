#include "store/recorder.h"

#include <condition_variable>
#include <cstdio>
#include <deque>
#include <filesystem>
#include <mutex>
#include <optional>
#include <thread>
#include <utility>

namespace tra::station {

namespace fs = std::filesystem;

struct Recorder::Impl {
  EpisodeIndex& index;
  std::function<void(const sim::EpisodeSummary&)> on_recorded;
  std::function<void(const std::string&)> on_failed;
  StoreHealth* store;
  mutable std::mutex mutex;
  std::condition_variable wake;
  std::deque<std::pair<sim::EpisodeRecord, EpisodeVideo>> queue;
  int writing = 0;
  bool stopping = false;
  std::thread thread;

  Impl(EpisodeIndex& i, std::function<void(const sim::EpisodeSummary&)> recorded,
       std::function<void(const std::string&)> failed, StoreHealth* s)
      : index(i), on_recorded(std::move(recorded)), on_failed(std::move(failed)), store(s) {}

  void run() {
    for (;;) {
      std::pair<sim::EpisodeRecord, EpisodeVideo> episode;
      {
        std::unique_lock lock(mutex);
        wake.wait(lock, [&] { return stopping || !queue.empty(); });
        if (queue.empty()) return;  // stopping with nothing left
        episode = std::move(queue.front());
        queue.pop_front();
        ++writing;
      }
      try {
        write(episode.first, episode.second);
      } catch (const std::exception& e) {
        // a callback that throws (an event that cannot be sent) costs its message, not the thread
        std::fprintf(stderr, "station: recorder: %s\n", e.what());
      }
      std::lock_guard lock(mutex);
      --writing;
    }
  }

  void fail(const std::string& message) {
    std::fprintf(stderr, "station: %s\n", message.c_str());
    if (store) store->record_failure(message);
    if (on_failed) on_failed(message);
  }

  void write(const sim::EpisodeRecord& record, const EpisodeVideo& video) {
    const std::string& id = record.summary.id;
    std::optional<fs::path> video_file;
    std::string video_problem;
    try {
      video_file = write_episode_video(record, video, index.video_path(id));
    } catch (const std::exception& e) {
      video_problem = e.what();
    }
    try {
      sim::write_episode_file(record, index.episode_path(id));
    } catch (const std::exception& e) {
      std::error_code ignored;
      if (video_file) fs::remove(*video_file, ignored);  // no video without its episode
      return fail("episode '" + id + "' was not recorded: " + e.what());
    }
    try {
      index.add(record.summary);
    } catch (const std::exception& e) {
      // the file is complete: the index takes it in when the store is next opened
      return fail("episode '" + id + "' was written but not indexed (" + e.what() +
                  "); it is indexed when the station next opens the recordings");
    }
    if (video_problem.empty()) {
      if (store) store->record_success();
    } else {
      fail("episode '" + id + "' was recorded without its video: " + video_problem);
    }
    if (on_recorded) on_recorded(record.summary);
  }
};

Recorder::Recorder(EpisodeIndex& index, std::function<void(const sim::EpisodeSummary&)> on_recorded,
                   std::function<void(const std::string&)> on_failed, StoreHealth* store)
    : impl_(std::make_unique<Impl>(index, std::move(on_recorded), std::move(on_failed), store)) {
  // videos of episodes a crash interrupted
  std::error_code ignored;
  for (const auto& entry : fs::directory_iterator(index.dir(), ignored)) {
    const std::string name = entry.path().filename().string();
    if (name.front() == '.' && name.find(".video.") != std::string::npos) fs::remove(entry.path(), ignored);
  }
  impl_->thread = std::thread([this] { impl_->run(); });
}

Recorder::~Recorder() {
  {
    std::lock_guard lock(impl_->mutex);
    impl_->stopping = true;
  }
  impl_->wake.notify_all();
  impl_->thread.join();
}

void Recorder::submit(sim::EpisodeRecord record, EpisodeVideo video) {
  {
    std::lock_guard lock(impl_->mutex);
    impl_->queue.emplace_back(std::move(record), std::move(video));
  }
  impl_->wake.notify_one();
}

int Recorder::pending() const {
  std::lock_guard lock(impl_->mutex);
  return static_cast<int>(impl_->queue.size()) + impl_->writing;
}

}  // namespace tra::station
