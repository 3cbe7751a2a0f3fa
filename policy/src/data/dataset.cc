#include "policy/dataset.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <map>
#include <memory>
#include <numeric>
#include <set>
#include <stdexcept>

#include "sim/base/error.h"
#include "sim/episodes/episode_file.h"
#include "sim/episodes/object_state.h"
#include "sim/physics/world.h"
#include "sim/tasks/task.h"

namespace tra::policy {
namespace {

namespace fs = std::filesystem;

// A dimension that barely moves in the data (a resting object's tilt) would otherwise be scaled
// up so far that the first nudge at test time reads as dozens of standard deviations: 1 cm, or
// about a degree of a quaternion component.
constexpr float kMinStd = 1e-2f;

void fnv(std::uint64_t& hash, const void* data, std::size_t size) {
  const auto* bytes = static_cast<const unsigned char*>(data);
  for (std::size_t i = 0; i < size; ++i) hash = (hash ^ bytes[i]) * 0x100000001b3ULL;
}

bool matches(const sim::EpisodeSummary& s, const DatasetFilter& f) {
  return (f.scene.empty() || s.scene == f.scene) && (f.kind.empty() || s.kind == f.kind) &&
         (f.driver.empty() || s.driver == f.driver) &&
         (f.tasks.empty() || std::find(f.tasks.begin(), f.tasks.end(), s.task) != f.tasks.end());
}

std::vector<fs::path> episode_files(const std::vector<fs::path>& sources) {
  std::vector<fs::path> files;
  for (const auto& source : sources) {
    std::error_code error;
    if (fs::is_directory(source, error)) {
      std::vector<fs::path> here;
      for (const auto& entry : fs::directory_iterator(source)) {
        const std::string name = entry.path().filename().string();
        if (entry.is_regular_file() && entry.path().extension() == ".h5" && name[0] != '.') {
          here.push_back(entry.path());
        }
      }
      std::sort(here.begin(), here.end());
      files.insert(files.end(), here.begin(), here.end());
    } else if (fs::is_regular_file(source, error)) {
      files.push_back(source);
    } else {
      throw std::invalid_argument("dataset source '" + source.string() +
                                  "': no such folder or file");
    }
  }
  return files;
}

Normalisation normalisation_of(const std::vector<const float*>& rows, int width) {
  Normalisation n;
  n.mean.assign(static_cast<std::size_t>(width), 0.0f);
  n.std.assign(static_cast<std::size_t>(width), 1.0f);
  if (rows.empty()) return n;
  std::vector<double> sum(static_cast<std::size_t>(width), 0.0), square(sum);
  for (const float* row : rows) {
    for (int i = 0; i < width; ++i) {
      sum[static_cast<std::size_t>(i)] += row[i];
      square[static_cast<std::size_t>(i)] += static_cast<double>(row[i]) * row[i];
    }
  }
  const auto count = static_cast<double>(rows.size());
  for (std::size_t i = 0; i < sum.size(); ++i) {
    const double mean = sum[i] / count;
    const double variance = std::max(0.0, square[i] / count - mean * mean);
    n.mean[i] = static_cast<float>(mean);
    n.std[i] = std::max(kMinStd, static_cast<float>(std::sqrt(variance)));
  }
  return n;
}

}  // namespace

Dataset::Dataset(std::string scene, int observation_size, std::vector<DatasetEpisode> episodes,
                 std::vector<std::string> tasks, std::vector<std::string> instructions,
                 int image_size)
    : scene_(std::move(scene)),
      observation_size_(observation_size),
      image_size_(image_size),
      episodes_(std::move(episodes)),
      tasks_(std::move(tasks)),
      instructions_(std::move(instructions)) {
  report_.episodes = static_cast<int>(episodes_.size());
}

Dataset Dataset::load(const std::vector<fs::path>& sources, const DatasetFilter& filter,
                      const ObservationSpec& spec) {
  const bool pixels = spec.mode == ObservationMode::kPixels;
  if (pixels && (spec.image_size < 1)) {
    throw std::invalid_argument("dataset: image size " + std::to_string(spec.image_size) +
                                " must be positive");
  }
  DatasetReport report;
  struct Taken {
    fs::path file;
    int index = 0;
    sim::EpisodeSummary summary;
  };
  std::vector<Taken> taken;
  std::string scene_name = filter.scene;
  std::map<std::string, std::vector<sim::Task>> tasks_of_scene;
  auto task_of = [&](const std::string& scene, const std::string& id) -> const sim::Task* {
    auto it = tasks_of_scene.find(scene);
    if (it == tasks_of_scene.end()) {
      std::vector<sim::Task> tasks;
      try {
        const sim::Scene s = sim::load_scene(scene);
        if (sim::scene_has_tasks(scene)) tasks = sim::load_tasks(s);
      } catch (const sim::InputError&) {
        // a scene that no longer exists: its episodes keep their recorded instruction only
      }
      it = tasks_of_scene.emplace(scene, std::move(tasks)).first;
    }
    for (const auto& t : it->second) {
      if (t.id == id) return &t;
    }
    return nullptr;
  };

  // an episode file is a dataset file of one demo; an export holds many
  std::vector<std::pair<fs::path, int>> demos;
  for (const auto& file : episode_files(sources)) {
    try {
      const int count = sim::dataset_file_episodes(file);
      for (int i = 0; i < count; ++i) demos.emplace_back(file, i);
    } catch (const sim::InputError& e) {
      ++report.files;
      report.unreadable.push_back(e.what());
    }
  }
  for (const auto& [file, index] : demos) {
    ++report.files;
    sim::EpisodeSummary summary;
    try {
      summary = sim::read_dataset_summary(file, index);
    } catch (const sim::InputError& e) {
      report.unreadable.push_back(e.what());
      continue;
    }
    if (!matches(summary, filter)) {
      ++report.filtered_out;
      continue;
    }
    if (const sim::Task* t = task_of(summary.scene, summary.task); t && t->compositional && !filter.include_compositional) {
      ++report.compositional;
      continue;
    }
    if (!summary.progress.success && !filter.include_failed) {
      ++report.failed;
      continue;
    }
    if (scene_name.empty()) scene_name = summary.scene;
    if (summary.scene != scene_name) {
      throw std::invalid_argument("dataset: episodes of several scenes ('" + scene_name +
                                  "' and '" + summary.scene + "' in '" + file.string() +
                                  "'); pick one with a scene filter");
    }
    if (const sim::Task* t = task_of(summary.scene, summary.task); t && t->compositional) {
      ++report.compositional_taken;
    }
    taken.push_back({file, index, std::move(summary)});
  }
  if (taken.empty()) {
    std::string why = std::to_string(report.files) + " episodes, " +
                      std::to_string(report.filtered_out) + " not matching the filter, " +
                      std::to_string(report.failed) + " failed, " +
                      std::to_string(report.compositional) + " of compositional tasks, " +
                      std::to_string(report.unreadable.size()) + " unreadable";
    std::string where;
    for (const auto& s : sources) where += (where.empty() ? "" : ", ") + s.string();
    throw std::invalid_argument("dataset: no episodes to learn from in " + where + " (" + why +
                                ")");
  }

  const sim::Scene scene = sim::load_scene(scene_name);
  const StateObservation observe(scene);
  const int observation_size = pixels ? 7 : observe.size();
  int frame_size = 0;  // pixels: every episode's frames must be of the first one's size
  std::unique_ptr<sim::World> world;  // only for files recorded before object states were
  std::vector<DatasetEpisode> episodes;
  std::vector<std::string> instructions;
  std::map<std::string, int> instruction_ids;
  std::set<std::string> task_ids;
  auto instruction_id = [&](const std::string& text) {
    const auto [it, added] = instruction_ids.emplace(text, static_cast<int>(instructions.size()));
    if (added) instructions.push_back(text);
    return it->second;
  };
  for (const auto& [file, index, summary] : taken) {
    sim::EpisodeRecord record;
    try {
      record = sim::read_dataset_episode(file, index,
                                         pixels ? sim::EpisodeContent::kEverything
                                                : sim::EpisodeContent::kWithoutFrames);
      if (!pixels && record.object_states.empty()) {
        if (!world) world = std::make_unique<sim::World>(scene);
        record.object_states = sim::object_states_of(*world, record.states);
      }
      DatasetEpisode e;
      e.id = summary.id;
      e.task = summary.task;
      e.steps = summary.steps;
      e.observations.reserve(static_cast<std::size_t>(e.steps + 1) *
                             static_cast<std::size_t>(observation_size));
      for (int t = 0; t <= e.steps; ++t) {
        const auto& proprio = record.proprio[static_cast<std::size_t>(t)];
        if (pixels) {
          for (const double v : proprio) e.observations.push_back(static_cast<float>(v));
        } else {
          const auto row = observe(proprio, record.object_states[static_cast<std::size_t>(t)]);
          e.observations.insert(e.observations.end(), row.begin(), row.end());
        }
      }
      if (pixels) {
        const auto frames = record.frames.find(kPolicyCamera);
        if (frames == record.frames.end()) {
          throw std::invalid_argument(std::string("no ") + kPolicyCamera +
                                      " frames (recorded with --no-frames?), which pixels "
                                      "mode learns from");
        }
        const int side = frames->second.front().width;
        if (frame_size != 0 && side != frame_size) {
          throw std::invalid_argument(std::string(kPolicyCamera) + " frames of " + std::to_string(side) +
                                      " pixels, where the first episode's are " +
                                      std::to_string(frame_size));
        }
        frame_size = side;
        e.images.reserve(static_cast<std::size_t>(e.steps + 1) * 3 *
                         static_cast<std::size_t>(spec.image_size * spec.image_size));
        for (const auto& frame : frames->second) {
          const auto small = downsample(frame, spec.image_size);
          e.images.insert(e.images.end(), small.begin(), small.end());
        }
      }
      for (const auto& a : record.actions) {
        for (const double v : a) e.actions.push_back(static_cast<float>(v));
      }
      e.instructions.push_back(instruction_id(summary.instruction));
      if (const sim::Task* t = task_of(summary.scene, summary.task)) {
        e.instructions.front() = instruction_id(t->instruction);
        if (summary.instruction != t->instruction) {
          e.instructions.push_back(instruction_id(summary.instruction));
        }
        for (const auto& p : t->paraphrases) e.instructions.push_back(instruction_id(p));
      }
      e.staged_tasks = summary.start.staged_tasks;
      task_ids.insert(e.task);
      episodes.push_back(std::move(e));
    } catch (const std::exception& error) {
      // an unreadable file or one recorded by another build: say which, learn from the rest
      report.unreadable.push_back(file.string() + (index > 0 ? " demo " + std::to_string(index) : "") +
                                  ": " + error.what());
    }
  }
  std::vector<std::string> tasks(task_ids.begin(), task_ids.end());
  for (auto& e : episodes) {
    e.task_index = static_cast<int>(std::lower_bound(tasks.begin(), tasks.end(), e.task) -
                                    tasks.begin());
  }
  Dataset dataset(scene_name, observation_size, std::move(episodes), std::move(tasks),
                  std::move(instructions), pixels ? spec.image_size : 0);
  report.episodes = static_cast<int>(dataset.episodes_.size());
  dataset.report_ = std::move(report);
  dataset.frame_size_ = frame_size;
  if (dataset.episodes_.empty()) {
    throw std::invalid_argument("dataset: none of the " + std::to_string(taken.size()) +
                                " matching episodes could be read; first: " +
                                dataset.report_.unreadable.front());
  }
  return dataset;
}

long long Dataset::steps() const {
  long long total = 0;
  for (const auto& e : episodes_) total += e.steps;
  return total;
}

Normalisation Dataset::observation_normalisation() const {
  std::vector<const float*> rows;
  for (const auto& e : episodes_) {
    for (int t = 0; t <= e.steps; ++t) {
      rows.push_back(e.observations.data() + static_cast<std::size_t>(t * observation_size_));
    }
  }
  return normalisation_of(rows, observation_size_);
}

Normalisation Dataset::action_normalisation() const {
  std::vector<const float*> rows;
  for (const auto& e : episodes_) {
    for (int t = 0; t < e.steps; ++t) rows.push_back(e.actions.data() + 7 * t);
  }
  return normalisation_of(rows, 6);
}

Vocabulary Dataset::vocabulary() const { return Vocabulary::build(instructions_); }

std::string Dataset::fingerprint() const {
  std::uint64_t hash = 0xcbf29ce484222325ULL;
  fnv(hash, scene_.data(), scene_.size());
  fnv(hash, &observation_size_, sizeof observation_size_);
  if (image_size_ > 0) fnv(hash, &image_size_, sizeof image_size_);
  for (const auto& e : episodes_) {
    fnv(hash, e.id.data(), e.id.size() + 1);
    fnv(hash, &e.steps, sizeof e.steps);
  }
  char hex[17];
  std::snprintf(hex, sizeof hex, "%016llx", static_cast<unsigned long long>(hash));
  return hex;
}

const std::vector<StitchJoin>& Dataset::stitch() {
  if (!joins_.empty()) return joins_;
  // the goals that hold at a start and at an end, as a sorted key
  auto key_of = [](std::vector<std::string> goals) {
    std::sort(goals.begin(), goals.end());
    goals.erase(std::unique(goals.begin(), goals.end()), goals.end());
    std::string key;
    for (const auto& g : goals) key += g + "\n";
    return key;
  };
  std::map<std::string, std::vector<int>> starting_at;
  for (std::size_t i = 0; i < episodes_.size(); ++i) {
    starting_at[key_of(episodes_[i].staged_tasks)].push_back(static_cast<int>(i));
  }
  std::map<std::pair<int, int>, int> composite;  // (first task, second task) -> its task index
  for (std::size_t a = 0; a < episodes_.size(); ++a) {
    const DatasetEpisode& first = episodes_[a];
    std::vector<std::string> after = first.staged_tasks;
    after.push_back(first.task);
    const auto met = starting_at.find(key_of(after));
    if (met == starting_at.end()) continue;
    if (first.steps < 1) continue;
    for (const int b : met->second) {
      const DatasetEpisode& second = episodes_[static_cast<std::size_t>(b)];
      if (second.task_index == first.task_index || second.steps < 1) continue;
      const std::pair<int, int> pair{first.task_index, second.task_index};
      auto it = composite.find(pair);
      if (it == composite.end()) {
        const int task = static_cast<int>(tasks_.size());
        tasks_.push_back(first.task + "+" + second.task);
        // each demonstration's first sentence is its task's own instruction
        const std::string& x = instructions_[static_cast<std::size_t>(first.instructions.front())];
        const std::string& y = instructions_[static_cast<std::size_t>(second.instructions.front())];
        std::vector<int>& sentences = composite_instructions_[task];
        for (const std::string& text :
             {x + " and then " + y, x + ", then " + y, "first " + x + ", then " + y}) {
          sentences.push_back(static_cast<int>(instructions_.size()));
          instructions_.push_back(text);
        }
        it = composite.emplace(pair, task).first;
      }
      joins_.push_back({static_cast<int>(a), b, it->second});
    }
  }
  return joins_;
}

const std::vector<int>& Dataset::composite_instructions(int task) const {
  static const std::vector<int> none;
  const auto it = composite_instructions_.find(task);
  return it == composite_instructions_.end() ? none : it->second;
}

std::pair<Dataset, Dataset> Dataset::split(double fraction, std::uint64_t seed) const {
  std::mt19937_64 rng(seed);
  std::vector<std::vector<std::size_t>> by_task(tasks_.size());
  for (std::size_t i = 0; i < episodes_.size(); ++i) {
    by_task[static_cast<std::size_t>(episodes_[i].task_index)].push_back(i);
  }
  std::vector<DatasetEpisode> first, second;
  for (auto& indices : by_task) {
    std::shuffle(indices.begin(), indices.end(), rng);
    auto held = static_cast<std::size_t>(std::lround(fraction * static_cast<double>(indices.size())));
    if (indices.size() >= 2) held = std::clamp<std::size_t>(held, 1, indices.size() - 1);
    for (std::size_t k = 0; k < indices.size(); ++k) {
      (k < held ? second : first).push_back(episodes_[indices[k]]);
    }
  }
  std::pair<Dataset, Dataset> halves{
      Dataset(scene_, observation_size_, std::move(first), tasks_, instructions_, image_size_),
      Dataset(scene_, observation_size_, std::move(second), tasks_, instructions_, image_size_)};
  halves.first.frame_size_ = halves.second.frame_size_ = frame_size_;
  return halves;
}

BatchSampler::BatchSampler(const Dataset& dataset, SamplerOptions options)
    : dataset_(dataset), options_(options), rng_(options.seed) {
  if (options_.batch_size < 1) throw std::invalid_argument("batch size must be at least 1");
  if (!(options_.gamma >= 0.0 && options_.gamma < 1.0)) {
    throw std::invalid_argument("gamma must be in [0, 1)");
  }
  options_.per_episode = std::max(1, options_.per_episode);
}

int BatchSampler::geometric_offset(std::mt19937_64& rng, double gamma) {
  // failures before the first success of probability 1 - gamma, plus one
  std::geometric_distribution<int> geometric(1.0 - gamma);
  return 1 + geometric(rng);
}

Batch BatchSampler::next() {
  const auto& episodes = dataset_.episodes();
  const int width = dataset_.observation_size();
  Batch b;
  b.size = options_.batch_size;
  b.observation_size = width;
  const auto rows = static_cast<std::size_t>(b.size);
  const auto w = static_cast<std::size_t>(width);
  b.observations.resize(rows * w);
  const bool next = options_.next_observations;
  if (next) b.next_observations.resize(rows * w);
  b.futures.resize(rows * w);
  b.goals.resize(rows * w);
  b.actions.resize(rows * 7);
  b.image_size = dataset_.image_size();
  const auto image_bytes = static_cast<std::size_t>(3 * b.image_size * b.image_size);
  for (auto* images : {&b.images, &b.future_images, &b.goal_images}) {
    images->resize(rows * image_bytes);
  }
  if (next) b.next_images.resize(rows * image_bytes);
  std::uniform_int_distribution<std::size_t> pick_episode(0, episodes.size() - 1);
  std::size_t episode = 0;
  const std::vector<StitchJoin>& joins = dataset_.joins();
  // drawn only when stitching, so that plain runs draw the batches they drew before it existed
  const bool stitching = !joins.empty() && options_.stitch > 0.0;
  std::bernoulli_distribution stitched(stitching ? options_.stitch : 0.0);
  for (int i = 0; i < b.size; ++i) {
    if (stitching && stitched(rng_)) {
      add_stitched_row(b, i, joins[std::uniform_int_distribution<std::size_t>(0, joins.size() - 1)(rng_)]);
      continue;
    }
    // a run of per_episode elements from one episode, each at its own time
    if (i % options_.per_episode == 0) {
      do {
        episode = pick_episode(rng_);
      } while (episodes[episode].steps < 1);
    }
    const DatasetEpisode& e = episodes[episode];
    const int t = std::uniform_int_distribution<int>(0, e.steps - 1)(rng_);
    const int k = geometric_offset(rng_, options_.gamma);
    const int future = std::min(t + k, e.steps);
    const auto row = static_cast<std::size_t>(i);
    auto copy = [&](std::vector<float>& to, int step) {
      std::copy_n(e.observations.begin() + static_cast<std::ptrdiff_t>(step) * width, width,
                  to.begin() + static_cast<std::ptrdiff_t>(row * w));
    };
    copy(b.observations, t);
    if (next) copy(b.next_observations, t + 1);
    copy(b.futures, future);
    copy(b.goals, e.steps);
    if (image_bytes > 0) {
      auto copy_image = [&](std::vector<std::uint8_t>& to, int step) {
        std::copy_n(e.images.begin() + static_cast<std::ptrdiff_t>(step * image_bytes), image_bytes,
                    to.begin() + static_cast<std::ptrdiff_t>(row * image_bytes));
      };
      copy_image(b.images, t);
      if (next) copy_image(b.next_images, t + 1);
      copy_image(b.future_images, future);
      copy_image(b.goal_images, e.steps);
    }
    std::copy_n(e.actions.begin() + 7 * t, 7, b.actions.begin() + static_cast<std::ptrdiff_t>(7 * row));
    const auto which = std::uniform_int_distribution<std::size_t>(0, e.instructions.size() - 1)(rng_);
    b.instructions.push_back(e.instructions[which]);
    b.episodes.push_back(static_cast<int>(episode));
    b.tasks.push_back(e.task_index);
    b.times.push_back(t);
    b.offsets.push_back(future - t);
    if (future == e.steps) ++b.positives_at_last_state;
  }
  return b;
}

void BatchSampler::add_stitched_row(Batch& b, int i, const StitchJoin& join) {
  const auto& episodes = dataset_.episodes();
  const DatasetEpisode& first = episodes[static_cast<std::size_t>(join.first)];
  const DatasetEpisode& second = episodes[static_cast<std::size_t>(join.second)];
  const auto w = static_cast<std::size_t>(dataset_.observation_size());
  const auto image_bytes = static_cast<std::size_t>(3 * b.image_size * b.image_size);
  const auto row = static_cast<std::size_t>(i);
  const int t = std::uniform_int_distribution<int>(0, first.steps - 1)(rng_);
  const int along = t + geometric_offset(rng_, options_.gamma);
  // the first's last state stands for the second's first
  auto at = [&](int step) -> std::pair<const DatasetEpisode*, int> {
    if (step <= first.steps) return {&first, step};
    return {&second, std::min(step - first.steps, second.steps)};
  };
  auto copy = [&](std::vector<float>& to, std::vector<std::uint8_t>& images,
                  std::pair<const DatasetEpisode*, int> where) {
    const auto [e, step] = where;
    std::copy_n(e->observations.begin() + static_cast<std::ptrdiff_t>(step * w), w,
                to.begin() + static_cast<std::ptrdiff_t>(row * w));
    if (image_bytes == 0) return;
    std::copy_n(e->images.begin() + static_cast<std::ptrdiff_t>(step * image_bytes), image_bytes,
                images.begin() + static_cast<std::ptrdiff_t>(row * image_bytes));
  };
  copy(b.observations, b.images, {&first, t});
  if (options_.next_observations) copy(b.next_observations, b.next_images, {&first, t + 1});
  const auto future = at(along);
  copy(b.futures, b.future_images, future);
  copy(b.goals, b.goal_images, {&second, second.steps});
  std::copy_n(first.actions.begin() + 7 * t, 7, b.actions.begin() + static_cast<std::ptrdiff_t>(7 * row));
  const std::vector<int>& sentences = dataset_.composite_instructions(join.task);
  b.instructions.push_back(sentences[std::uniform_int_distribution<std::size_t>(0, sentences.size() - 1)(rng_)]);
  b.episodes.push_back(join.first);
  b.tasks.push_back(join.task);
  b.times.push_back(t);
  b.offsets.push_back(std::min(along, first.steps + second.steps) - t);
  if (future.first == &second && future.second == second.steps) ++b.positives_at_last_state;
  ++b.stitched;
}

StageGap stage_gap(const Dataset& data) {
  StageGap gap;
  const auto& tasks = data.tasks();
  gap.tasks = static_cast<int>(tasks.size());
  if (tasks.size() < 2) return gap;
  const auto width = static_cast<std::size_t>(data.observation_size());
  using Point = std::array<double, 3>;
  auto at = [&](const DatasetEpisode& e, int step) {
    const float* row = e.observations.data() + static_cast<std::size_t>(step) * width;
    return Point{row[0], row[1], row[2]};
  };
  auto distance = [](const Point& a, const Point& b) {
    return std::sqrt((a[0] - b[0]) * (a[0] - b[0]) + (a[1] - b[1]) * (a[1] - b[1]) +
                     (a[2] - b[2]) * (a[2] - b[2]));
  };
  std::vector<Point> start(tasks.size(), Point{0, 0, 0});
  std::vector<int> count(tasks.size(), 0);
  for (const DatasetEpisode& e : data.episodes()) {
    const auto task = static_cast<std::size_t>(e.task_index);
    const Point p = at(e, 0);
    for (std::size_t i = 0; i < 3; ++i) start[task][i] += p[i];
    ++count[task];
  }
  for (std::size_t k = 0; k < tasks.size(); ++k) {
    for (double& v : start[k]) v /= std::max(1, count[k]);
  }
  double ends = 0, spread = 0;
  long long end_pairs = 0;
  for (const DatasetEpisode& e : data.episodes()) {
    const auto own = static_cast<std::size_t>(e.task_index);
    spread += distance(at(e, 0), start[own]);
    for (std::size_t k = 0; k < tasks.size(); ++k) {
      if (k == own || count[k] == 0) continue;
      ends += distance(at(e, e.steps), start[k]);
      ++end_pairs;
    }
  }
  gap.arm_end_to_next_start_m = end_pairs > 0 ? ends / static_cast<double>(end_pairs) : 0.0;
  gap.arm_start_spread_m = spread / static_cast<double>(data.episodes().size());
  return gap;
}

double expected_share_of_positives_at_last_state(const Dataset& data, double gamma) {
  double sum = 0;
  int episodes = 0;
  for (const DatasetEpisode& e : data.episodes()) {
    if (e.steps < 1) continue;
    // P(t + k >= T) = gamma^(T - 1 - t), averaged over t in [0, T)
    sum += (1 - std::pow(gamma, e.steps)) / ((1 - gamma) * e.steps);
    ++episodes;
  }
  return episodes > 0 ? sum / episodes : 0.0;
}

}  // namespace tra::policy
