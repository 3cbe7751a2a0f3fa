#include "cli/demos.h"

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <condition_variable>
#include <deque>
#include <exception>
#include <limits>
#include <memory>
#include <mutex>
#include <map>
#include <stdexcept>
#include <thread>

#include "base/args.h"
#include "base/clock.h"
#include "base/task_list.h"
#include "sim/base/error.h"
#include "sim/physics/world.h"

namespace tra::station {
namespace {

double steady_seconds() {
  return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count();
}

// one (task, seed) of the plan
struct WorkItem {
  std::size_t task = 0;
  std::uint64_t seed = 0;
};

// a worker's result for one item: its record, or what went wrong
struct Finished {
  std::size_t item = 0;
  std::optional<sim::EpisodeRecord> record;
  std::exception_ptr error;
  std::string diverged;  // a start the simulation could not settle: skipped, the run goes on
};

// workers push finished episodes, the writing thread pops them; bounded so that workers wait
// rather than pile up episodes (frames are megabytes) when writing falls behind
class FinishedQueue final {
 public:
  explicit FinishedQueue(std::size_t capacity) : capacity_(capacity) {}

  // false once closed: the run is over and the result is not wanted
  bool push(Finished finished) {
    std::unique_lock lock(mutex_);
    not_full_.wait(lock, [&] { return closed_ || queue_.size() < capacity_; });
    if (closed_) return false;
    queue_.push_back(std::move(finished));
    not_empty_.notify_one();
    return true;
  }

  Finished pop() {
    std::unique_lock lock(mutex_);
    not_empty_.wait(lock, [&] { return !queue_.empty(); });
    Finished finished = std::move(queue_.front());
    queue_.pop_front();
    not_full_.notify_one();
    return finished;
  }

  void close() {
    const std::lock_guard lock(mutex_);
    closed_ = true;
    not_full_.notify_all();
  }

 private:
  std::size_t capacity_;
  std::mutex mutex_;
  std::condition_variable not_full_, not_empty_;
  std::deque<Finished> queue_;
  bool closed_ = false;
};

// the worker threads; however record_demos leaves, they are told to stop and joined first
class Workers final {
 public:
  Workers(FinishedQueue& queue, std::atomic<bool>& stop) : queue_(queue), stop_(stop) {}
  ~Workers() {
    stop_ = true;
    queue_.close();
    for (auto& thread : threads_) thread.join();
  }
  Workers(const Workers&) = delete;
  Workers& operator=(const Workers&) = delete;

  template <typename F>
  void start(F&& work) {
    threads_.emplace_back(std::forward<F>(work));
  }

 private:
  FinishedQueue& queue_;
  std::atomic<bool>& stop_;
  std::vector<std::thread> threads_;
};

}  // namespace

std::vector<sim::Task> select_demo_tasks(const sim::Scene& scene,
                                         const std::optional<std::string>& task,
                                         const std::optional<std::string>& tasks,
                                         bool allow_compositional) {
  if (task && tasks) {
    throw std::invalid_argument("--task and --tasks: give one of them, not both");
  }
  if (!task && !tasks) {
    throw std::invalid_argument("--task T or --tasks training|ID,ID,... is required");
  }
  if (task && (*task == "training" || task->find(',') != std::string::npos)) {
    throw std::invalid_argument("--task: one task id, got '" + *task + "' (--tasks takes a list)");
  }
  return parse_task_list(task ? "task" : "tasks", task ? *task : *tasks, scene,
                         allow_compositional ? TaskKinds::kAny : TaskKinds::kSingleStep);
}

double parse_noise_flag(const std::string& text) {
  return parse_real_flag("noise", text, 0.0, std::numeric_limits<double>::max(),
                         "a standard deviation in metres (a number >= 0, e.g. 0.005)");
}

DemoCounts record_demos(const sim::Scene& scene, const DemoPlan& plan, EpisodeIndex& index,
                        const DemoWritten& on_written) {
  if (plan.tasks.empty()) throw std::invalid_argument("record_demos: no tasks to record");
  if (plan.episodes_per_task < 1 || plan.workers < 1) {
    throw std::invalid_argument("record_demos: needs at least one episode per task and a worker");
  }
  DemoCounts counts;
  std::vector<WorkItem> items;
  if (plan.seed_stride != 0 &&
      plan.seed_stride < static_cast<std::uint64_t>(plan.episodes_per_task)) {
    throw std::invalid_argument("record_demos: a seed stride of " +
                                std::to_string(plan.seed_stride) + " overlaps the " +
                                std::to_string(plan.episodes_per_task) +
                                " seeds of each task; give 0 or at least " +
                                std::to_string(plan.episodes_per_task));
  }
  // --resume: what the folder holds already, by task and seed
  std::map<std::pair<std::string, std::uint64_t>, bool> recorded;
  if (plan.resume) {
    EpisodeFilter filter;
    filter.scene = scene.name;
    filter.driver = "expert";
    filter.kind = "demo";
    filter.physics = sim::to_string(plan.physics);
    for (filter.offset = 0;; filter.offset += filter.limit) {
      const std::vector<EpisodeRow> rows = index.list(filter);
      for (const auto& row : rows) {
        recorded[{row.summary.task, row.summary.seed}] = row.summary.progress.success;
      }
      if (static_cast<int>(rows.size()) < filter.limit) break;
    }
  }
  for (std::size_t t = 0; t < plan.tasks.size(); ++t) {
    if (plan.tasks[t].scene != scene.name) {
      throw std::invalid_argument("record_demos: task '" + plan.tasks[t].id +
                                  "' belongs to scene '" + plan.tasks[t].scene + "', not '" +
                                  scene.name + "'");
    }
    counts.tasks.push_back({plan.tasks[t].id, 0, 0});
    for (int i = 0; i < plan.episodes_per_task; ++i) {
      const std::uint64_t seed = plan.first_seed + t * plan.seed_stride + static_cast<std::uint64_t>(i);
      const auto done = recorded.find({plan.tasks[t].id, seed});
      if (done == recorded.end()) {
        items.push_back({t, seed});
        continue;
      }
      ++counts.tasks[t].episodes;
      ++counts.episodes;
      ++counts.resumed;
      counts.tasks[t].successes += done->second ? 1 : 0;
      counts.successes += done->second ? 1 : 0;
    }
  }
  if (items.empty()) return counts;

  // every worker's World and Renderer are made here, one after another: loading a model is not
  // promised to be thread-safe, and a Renderer may be used from a thread other than its maker's
  const std::size_t worker_count = std::min(static_cast<std::size_t>(plan.workers), items.size());
  std::vector<std::unique_ptr<sim::World>> worlds;
  std::vector<std::unique_ptr<sim::Renderer>> renderers;
  for (std::size_t w = 0; w < worker_count; ++w) {
    sim::WorldOptions world_options;
    world_options.physics = plan.physics;
    worlds.push_back(std::make_unique<sim::World>(scene, world_options));
    if (!plan.recording.cameras.empty()) {
      renderers.push_back(std::make_unique<sim::Renderer>(worlds.back()->model(), plan.renderer));
    }
  }

  FinishedQueue queue(2 * worker_count);
  std::atomic<std::size_t> next_item{0};
  std::atomic<bool> stop{false};
  Workers workers(queue, stop);
  for (std::size_t w = 0; w < worker_count; ++w) {
    sim::World* world = worlds[w].get();
    sim::Renderer* renderer = renderers.empty() ? nullptr : renderers[w].get();
    workers.start([&, world, renderer] {
      while (!stop) {
        const std::size_t i = next_item.fetch_add(1);
        if (i >= items.size()) return;
        Finished finished;
        finished.item = i;
        try {
          finished.record = record_expert_episode(*world, renderer, plan.tasks[items[i].task],
                                                  items[i].seed, plan.recording);
        } catch (const sim::SimulationError& e) {
          finished.diverged = e.what();
        } catch (...) {
          finished.error = std::current_exception();
        }
        const bool failed = finished.error != nullptr;
        if (!queue.push(std::move(finished)) || failed) return;
      }
    });
  }

  for (std::size_t received = 0; received < items.size(); ++received) {
    Finished finished = queue.pop();
    if (finished.error) std::rethrow_exception(finished.error);
    if (!finished.record) {
      const WorkItem& item = items[finished.item];
      counts.diverged.push_back(plan.tasks[item.task].id + " seed " + std::to_string(item.seed) +
                                ": " + finished.diverged);
      continue;
    }
    const sim::EpisodeRecord& record = *finished.record;
    const sim::EpisodeSummary& e = record.summary;
    const std::filesystem::path file = index.episode_path(e.id);
    sim::write_episode_file(record, file);
    index.add(e);
    DemoCounts::Task& task = counts.tasks[items[finished.item].task];
    const int success = e.progress.success ? 1 : 0;
    ++task.episodes;
    task.successes += success;
    ++counts.episodes;
    counts.successes += success;
    if (on_written) on_written(e, file, counts);
  }
  return counts;
}

DemoProgress::DemoProgress(std::FILE* out, int total, bool in_place)
    : out_(out), total_(total), in_place_(in_place), started_s_(steady_seconds()) {}

std::string DemoProgress::line(int done, int total, int successes, double elapsed_s, int resumed) {
  constexpr int kBarWidth = 20;
  const int filled = total > 0 ? kBarWidth * done / total : kBarWidth;
  const std::string bar = std::string(static_cast<std::size_t>(filled), '#') +
                          std::string(static_cast<std::size_t>(kBarWidth - filled), '.');
  char text[256];
  if (done == 0) {
    std::snprintf(text, sizeof text, "demos %d/%d [%s] --%% successful, -- episodes/s, ETA --",
                  done, total, bar.c_str());
  } else {
    const double rate = elapsed_s > 0.0 ? (done - resumed) / elapsed_s : 0.0;
    const std::string eta = rate > 0.0 ? format_duration((total - done) / rate) : "--";
    std::snprintf(text, sizeof text, "demos %d/%d [%s] %.0f%% successful, %.2f episodes/s, ETA %s",
                  done, total, bar.c_str(), 100.0 * successes / done, rate, eta.c_str());
  }
  return text;
}

void DemoProgress::update(int done, int successes, int resumed) {
  done_ = done;
  successes_ = successes;
  const std::string text = line(done, total_, successes, steady_seconds() - started_s_, resumed);
  if (in_place_) {
    std::fprintf(out_, "\r%s\033[K", text.c_str());
    drawn_ = true;
  } else if (const int twentieths = total_ > 0 ? 20 * done / total_ : 20;
             twentieths > printed_twentieths_) {
    std::fprintf(out_, "%s\n", text.c_str());
    printed_twentieths_ = twentieths;
  }
  std::fflush(out_);
}

void DemoProgress::clear() {
  if (!in_place_ || !drawn_) return;
  std::fprintf(out_, "\r\033[K");
  std::fflush(out_);
  drawn_ = false;
}

void DemoProgress::finish() {
  clear();
  const double elapsed = steady_seconds() - started_s_;
  std::fprintf(out_, "demos: %d episodes in %.1f s (%.2f episodes/s), %d successful\n", done_,
               elapsed, elapsed > 0.0 ? done_ / elapsed : 0.0, successes_);
  std::fflush(out_);
}

}  // namespace tra::station
