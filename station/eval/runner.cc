#include "eval/runner.h"

#include <cctype>
#include <fstream>
#include <iterator>
#include <memory>
#include <optional>
#include <stdexcept>

#include "policies/driving_policy.h"
#include "policies/remote_policy.h"
#include "policy/policy.h"
#include "sim/base/error.h"
#include "sim/episodes/episode.h"
#include "sim/episodes/episode_file.h"
#include "sim/physics/world.h"
#include "sim/render/image.h"
#include "sim/scene/scene.h"
#include "sim/tasks/expert.h"
#include "sim/tasks/task.h"
#include "store/expert_recording.h"
#include "store/review_video.h"

namespace tra::station::eval {

namespace {

namespace fs = std::filesystem;

constexpr int kFrameSize = 128;  // as the live station records

// unique within the run by its index, which comes first and is never cut
std::string episode_id(const EvalPlan& plan, const PlannedEpisode& e) {
  std::string id = plan.request.run_id + "-e" + std::to_string(e.index) + "-" +
                   plan.arms[static_cast<std::size_t>(e.arm)].info.id + "-" + e.task.task;
  for (char& c : id) {
    const bool fine = std::isalnum(static_cast<unsigned char>(c)) || c == '_' || c == '-';
    if (!fine) c = '_';
  }
  return id.substr(0, 64);
}

// one scene's worlds: the episodes', and the one goal states are reached in
struct SceneWorlds {
  sim::World world;
  sim::World goal_world;
  std::vector<sim::Task> tasks;
  std::unique_ptr<sim::Renderer> renderer, goal_renderer;
  std::unique_ptr<ReviewVideoCapture> review;

  SceneWorlds(const std::string& name, const sim::WorldOptions& options)
      : world(sim::load_scene(name), options), goal_world(sim::load_scene(name), options) {
    tasks = sim::load_tasks(world.scene());
  }
  const sim::Task& task(const std::string& id) const {
    for (const sim::Task& t : tasks) {
      if (t.id == id) return t;
    }
    throw sim::InputError("scene '" + world.scene().name + "' has no task '" + id + "'");
  }
};

// Drives with the policy until it throws (a remote server that fails, a conditioning it refuses):
// then the episode ends there with the error, recorded like any other, and the run goes on.
class StopsOnFailure final : public sim::Driver {
 public:
  explicit StopsOnFailure(DrivingPolicy& policy) : policy_(policy) {}
  void fail(const std::string& why) { error_ = why; }
  sim::Action act(const sim::World& world) override {
    try {
      return policy_.act(world);
    } catch (const std::exception& e) {
      fail(e.what());
      return sim::Action{};  // not applied: the episode ends before it
    }
  }
  bool finished() const override { return error_.has_value(); }
  std::string name() const override { return policy_.name(); }
  const std::optional<std::string>& error() const { return error_; }

 private:
  DrivingPolicy& policy_;
  std::optional<std::string> error_;
};

// a worker killed mid-write leaves its last row without its newline; cut it off before
// appending, so that the next row starts a line of its own (that episode runs again)
void drop_unfinished_row(const fs::path& results) {
  if (!fs::exists(results)) return;
  std::string text;
  {
    std::ifstream in(results, std::ios::binary);
    text.assign(std::istreambuf_iterator<char>(in), {});
  }
  if (text.empty() || text.back() == '\n') return;
  const auto last_newline = text.rfind('\n');
  fs::resize_file(results, last_newline == std::string::npos ? 0 : last_newline + 1);
}

}  // namespace

fs::path RunFolder::worker_results(int worker) const {
  return results() / ("worker-" + std::to_string(worker) + ".jsonl");
}
fs::path RunFolder::worker_log(int worker) const {
  return root / "logs" / ("worker-" + std::to_string(worker) + ".log");
}

void check_worker_options(const WorkerOptions& options) {
  if (options.video != "policy" && options.video != "hq" && options.video != "none") {
    throw std::invalid_argument("--video: expected policy, hq or none, got '" + options.video + "'");
  }
}

fs::path suite_table_path(const fs::path& store, const std::string& run_id) {
  return store / "suites" / (run_id + ".json");
}

nlohmann::json outcome_json(const EpisodeOutcome& o) {
  nlohmann::json j = {{"scene", o.scene},   {"task", o.task},       {"set", o.set},
                      {"method", o.method}, {"checkpoint", o.checkpoint}, {"conditioning", o.conditioning},
                      {"seed", o.seed},     {"success", o.success}, {"partial", o.partial},
                      {"steps", o.steps},   {"episode_id", o.episode_id}};
  if (!o.sub_goals.empty()) {
    j["sub_goals_met"] = nlohmann::json::array();
    for (const SubGoalMet& g : o.sub_goals) {
      j["sub_goals_met"].push_back(
          {{"description", g.description}, {"met", g.met}, {"out_of_order", g.out_of_order}});
    }
  }
  return j;
}

nlohmann::json row_json(const EpisodeRow& row) {
  return {{"index", row.index},        {"success", row.success}, {"partial", row.partial},
          {"steps", row.steps},        {"episode_id", row.episode_id},
          {"error", row.error},        {"goal_met", row.goal_met}, {"wall_s", row.wall_s}};
}

EpisodeRow row_from_json(const nlohmann::json& j) {
  EpisodeRow row;
  row.index = j.at("index").get<int>();
  row.success = j.at("success").get<bool>();
  row.partial = j.at("partial").get<double>();
  row.steps = j.at("steps").get<int>();
  row.episode_id = j.at("episode_id").get<std::string>();
  row.error = j.at("error").get<std::string>();
  row.goal_met = j.at("goal_met").get<bool>();
  row.wall_s = j.at("wall_s").get<double>();
  return row;
}

void run_worker(const EvalPlan& plan, const RunFolder& folder, int worker, int workers,
                const std::map<int, EpisodeRow>& done, const WorkerOptions& options) {
  if (workers < 1 || worker < 0 || worker >= workers) {
    throw std::invalid_argument("worker " + std::to_string(worker) + " of " +
                                std::to_string(workers) + " does not exist");
  }
  check_worker_options(options);
  const bool frames = options.video != "none";
  const bool review_video = options.video == "hq";
  fs::create_directories(folder.episodes());
  fs::create_directories(folder.results());
  drop_unfinished_row(folder.worker_results(worker));
  std::ofstream rows(folder.worker_results(worker), std::ios::app);
  if (!rows) throw std::runtime_error("cannot write '" + folder.worker_results(worker).string() + "'");

  std::map<std::string, std::unique_ptr<SceneWorlds>> scenes;
  std::map<int, std::unique_ptr<DrivingPolicy>> policies;
  // the goal of the group being run: computed once, for every checkpoint of it
  int goal_group = -1;
  bool goal_met = false;
  std::optional<sim::Image> goal_image;

  for (const PlannedEpisode& e : plan.episodes) {
    // the shard's groups in turn, dealt to its workers
    if (!in_shard(plan.request, e.group) || (e.group / plan.request.shards) % workers != worker ||
        done.count(e.index)) {
      continue;
    }
    auto& worlds = scenes[e.task.scene];
    if (!worlds) {
      sim::WorldOptions world_options;
      world_options.physics = plan.request.physics;
      worlds = std::make_unique<SceneWorlds>(e.task.scene, world_options);
      if (frames) {
        worlds->renderer = std::make_unique<sim::Renderer>(worlds->world.model(), options.renderer);
        worlds->goal_renderer =
            std::make_unique<sim::Renderer>(worlds->goal_world.model(), options.renderer);
      }
      if (review_video) {
        worlds->review = std::make_unique<ReviewVideoCapture>(ReviewVideoOptions{},
                                                              *worlds->renderer, worlds->world);
      }
    }
    const sim::Task& task = worlds->task(e.task.task);
    const EvalArm& arm = plan.arms[static_cast<std::size_t>(e.arm)];
    auto& policy = policies[e.arm];
    if (!policy) {
      policy = arm.remote ? remote_policy(*arm.remote, options.renderer)
                          : local_policy(policy::Policy::load(arm.checkpoint, arm.info.scene,
                                                                   plan.request.inference));
    }
    StopsOnFailure driver(*policy);

    std::optional<sim::Image> researchers_goal;
    if (e.conditioning == "goal") {
      if (goal_group != e.group) {
        const sim::EpisodeResult reached =
            sim::run_expert_episode(worlds->goal_world, task, e.seed, /*record=*/false);
        goal_met = reached.progress.success;
        goal_image.reset();
        if (frames) {
          goal_image = worlds->goal_renderer->render(worlds->goal_world.data(), "over_shoulder",
                                                     kFrameSize, kFrameSize);
        }
        goal_group = e.group;
      }
    }
    try {
      if (e.conditioning != "goal") {
        policy->condition_on_instruction(e.instruction);
      } else if (e.goal_image.empty()) {
        policy->condition_on_goal(worlds->goal_world);
      } else {
        researchers_goal = sim::read_png(e.goal_image.string());
        policy->condition_on_goal_image(*researchers_goal, worlds->goal_world.proprio());
      }
    } catch (const std::exception& error) {
      driver.fail(error.what());  // recorded as an episode that never moved
    }

    RecordingOptions recording;
    if (!frames) recording.cameras.clear();
    recording.frame_width = recording.frame_height = kFrameSize;
    recording.kind = "eval";
    recording.stop_on_success = true;
    recording.review_video = worlds->review.get();
    sim::EpisodeRecord record =
        record_episode(worlds->world, worlds->renderer.get(), task, driver, e.seed, recording);
    sim::EpisodeSummary& s = record.summary;
    if (driver.error()) s.error = "the policy failed: " + *driver.error();
    s.id = episode_id(plan, e);
    s.instruction = e.instruction;
    s.checkpoint = arm.info.id;
    s.conditioning = e.conditioning;
    s.suite_run = plan.request.run_id;
    if (const nlohmann::json chained = policy->plan(); !chained.is_null()) s.plan = chained.dump();
    if (e.conditioning == "goal" && (researchers_goal || goal_image)) {
      record.goal_image = researchers_goal ? researchers_goal : goal_image;
      s.has_goal_image = true;
    }
    // the video first, as the recorder does: a file in the store always has its video
    if (frames) {
      write_episode_video(record, worlds->review ? worlds->review->take() : EpisodeVideo{},
                          folder.episodes() / (s.id + ".mp4"));
    }
    sim::write_episode_file(record, folder.episodes() / (s.id + ".h5"));

    EpisodeRow row;
    row.index = e.index;
    row.success = s.progress.success;
    row.partial = s.progress.partial;
    row.steps = s.steps;
    row.episode_id = s.id;
    row.error = s.error.value_or("");
    row.goal_met = e.conditioning != "goal" || goal_met;
    row.wall_s = s.wall_s;
    rows << row_json(row).dump() << "\n" << std::flush;
    if (!rows) throw std::runtime_error("cannot write '" + folder.worker_results(worker).string() + "'");
  }
}

std::map<int, EpisodeRow> read_rows(const RunFolder& folder) {
  std::map<int, EpisodeRow> rows;
  if (!fs::is_directory(folder.results())) return rows;
  for (const auto& entry : fs::directory_iterator(folder.results())) {
    if (entry.path().extension() != ".jsonl") continue;
    std::ifstream in(entry.path());
    std::string line;
    for (int number = 1; std::getline(in, line); ++number) {
      if (line.empty()) continue;
      try {
        const EpisodeRow row = row_from_json(nlohmann::json::parse(line));
        rows[row.index] = row;
      } catch (const nlohmann::json::exception& e) {
        // a worker killed mid-write leaves its last line unfinished: that episode runs again
        if (in.peek() == std::char_traits<char>::eof()) break;
        throw std::invalid_argument("'" + entry.path().string() + "': line " +
                                    std::to_string(number) + ": " + e.what());
      }
    }
  }
  return rows;
}

std::vector<EpisodeOutcome> outcomes_of(const EvalPlan& plan,
                                        const std::map<int, EpisodeRow>& rows) {
  std::vector<EpisodeOutcome> out;
  for (const PlannedEpisode& e : plan.episodes) {
    const auto it = rows.find(e.index);
    if (it == rows.end()) continue;
    const EvalArm& arm = plan.arms[static_cast<std::size_t>(e.arm)];
    out.push_back({e.task.scene, e.task.task, e.task.set, arm.method, arm.info.id, e.conditioning,
                   e.seed, it->second.success, it->second.partial, it->second.steps,
                   it->second.episode_id, {}});
  }
  return out;
}

}  // namespace tra::station::eval
