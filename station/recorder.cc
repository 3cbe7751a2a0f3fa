#include "recorder.h"

#include <condition_variable>
#include <cstdio>
#include <deque>
#include <filesystem>
#include <mutex>
#include <thread>

#include "sim/video.h"

namespace tra::station {

namespace fs = std::filesystem;

namespace {

// the control rate, at which episodes record their frames
constexpr double kVideoFps = 5.0;

void write_video(const sim::EpisodeRecord& record, const fs::path& final_path) {
  const auto frames = record.frames.find("over_shoulder");
  if (frames == record.frames.end() || frames->second.empty()) return;
  // written under a hidden name, then renamed, so a crash never leaves a half video in view
  const fs::path partial = final_path.parent_path() / ("." + record.summary.id + ".video.tmp");
  const sim::Image& first = frames->second.front();
  sim::VideoWriter writer(partial, kVideoFps, first.width, first.height);
  for (const sim::Image& frame : frames->second) writer.write(frame);
  writer.close();
  fs::rename(writer.path(), fs::path(final_path).replace_extension(writer.path().extension()));
}

}  // namespace

struct Recorder::Impl {
  EpisodeIndex& index;
  std::function<void(const sim::EpisodeSummary&)> on_recorded;
  std::function<void(const std::string&)> on_failed;
  mutable std::mutex mutex;
  std::condition_variable wake;
  std::deque<sim::EpisodeRecord> queue;
  int writing = 0;
  bool stopping = false;
  std::thread thread;

  Impl(EpisodeIndex& i, std::function<void(const sim::EpisodeSummary&)> recorded,
       std::function<void(const std::string&)> failed)
      : index(i), on_recorded(std::move(recorded)), on_failed(std::move(failed)) {}

  void run() {
    for (;;) {
      sim::EpisodeRecord record;
      {
        std::unique_lock lock(mutex);
        wake.wait(lock, [&] { return stopping || !queue.empty(); });
        if (queue.empty()) return;  // stopping with nothing left
        record = std::move(queue.front());
        queue.pop_front();
        ++writing;
      }
      write(record);
      std::lock_guard lock(mutex);
      --writing;
    }
  }

  void write(const sim::EpisodeRecord& record) {
    try {
      const fs::path path = index.episode_path(record.summary.id);
      write_video(record, index.video_path(record.summary.id));
      sim::write_episode_file(record, path);
      index.add(record.summary);
      if (on_recorded) on_recorded(record.summary);
    } catch (const std::exception& e) {
      const std::string message = "episode '" + record.summary.id + "' was not recorded: " + e.what();
      std::fprintf(stderr, "station: %s\n", message.c_str());
      if (on_failed) on_failed(message);
    }
  }
};

Recorder::Recorder(EpisodeIndex& index, std::function<void(const sim::EpisodeSummary&)> on_recorded,
                   std::function<void(const std::string&)> on_failed)
    : impl_(std::make_unique<Impl>(index, std::move(on_recorded), std::move(on_failed))) {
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

void Recorder::submit(sim::EpisodeRecord record) {
  {
    std::lock_guard lock(impl_->mutex);
    impl_->queue.push_back(std::move(record));
  }
  impl_->wake.notify_one();
}

int Recorder::pending() const {
  std::lock_guard lock(impl_->mutex);
  return static_cast<int>(impl_->queue.size()) + impl_->writing;
}

}  // namespace tra::station
