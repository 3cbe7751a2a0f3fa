#include "eval/plan.h"

#include <algorithm>
#include <cctype>
#include <fstream>
#include <map>
#include <stdexcept>

#include "base/inference_flags.h"
#include "policy/config.h"
#include "sim/base/error.h"
#include "sim/render/image.h"
#include "sim/scene/scene.h"

namespace tra::station::eval {

namespace {

namespace fs = std::filesystem;

// --instructions FILE and --goal-images FILE: task -> the values of its lines, in order; the task
// named by its id or as SCENE:TASK
std::map<std::string, std::vector<std::string>> read_task_file(const std::string& flag,
                                                               const fs::path& path,
                                                               const std::string& value,
                                                               const std::vector<SuiteTask>& tasks) {
  std::ifstream in(path);
  if (!in) throw std::invalid_argument(flag + " '" + path.string() + "': cannot read it");
  std::map<std::string, std::vector<std::string>> values;
  std::string line;
  for (int number = 1; std::getline(in, line); ++number) {
    if (!line.empty() && line.back() == '\r') line.pop_back();
    if (line.empty() || line.front() == '#') continue;
    const auto tab = line.find('\t');
    const std::string where = flag + " '" + path.string() + "': line " + std::to_string(number);
    if (tab == std::string::npos || tab == 0 || tab + 1 == line.size()) {
      throw std::invalid_argument(where + ": expected a task id, a tab and " + value);
    }
    const std::string task = line.substr(0, tab);
    const bool known = std::any_of(tasks.begin(), tasks.end(), [&](const SuiteTask& t) {
      return t.task == task || t.scene + ":" + t.task == task;
    });
    if (!known) throw std::invalid_argument(where + ": the suite has no task '" + task + "'");
    values[task].push_back(line.substr(tab + 1));
  }
  return values;
}

// the values a task's lines gave it (by id or SCENE:TASK), or `fallback`
std::vector<std::string> values_of(const std::map<std::string, std::vector<std::string>>& file,
                                   const SuiteTask& task, std::vector<std::string> fallback) {
  for (const std::string& key : {task.task, task.scene + ":" + task.task}) {
    if (file.count(key)) fallback = file.at(key);
  }
  return fallback;
}

// --goal-images FILE: each image checked against the pixels checkpoints of its task's scene,
// once, by reading it; paths relative to the file's folder
std::map<std::string, std::vector<std::string>> read_goal_image_file(
    const fs::path& path, const std::vector<SuiteTask>& tasks, const std::vector<EvalArm>& arms,
    const std::vector<std::string>& conditionings) {
  auto images = read_task_file("--goal-images", path, "a goal image", tasks);
  const bool goals = std::find(conditionings.begin(), conditionings.end(), "goal") != conditionings.end();
  for (auto& [task, files] : images) {
    const std::string where = "--goal-images '" + path.string() + "': task '" + task + "'";
    for (std::string& file : files) {
      fs::path image_path = file;
      if (image_path.is_relative()) image_path = path.parent_path() / image_path;
      if (!fs::is_regular_file(image_path)) {
        throw std::invalid_argument(where + ": goal image '" + image_path.string() + "' does not exist");
      }
      file = image_path.string();
      sim::Image image;
      try {
        image = sim::read_png(file);
      } catch (const std::exception& e) {
        throw std::invalid_argument(where + ": " + e.what());
      }
      for (const SuiteTask& t : tasks) {
        if (t.task != task && t.scene + ":" + t.task != task) continue;
        for (const EvalArm& arm : arms) {
          if (!arm.runs_scene(t.scene) || !goals || !arm.takes("goal")) continue;
          if (!arm.sees_pixels()) {
            throw std::invalid_argument(where + ": checkpoint '" + arm.info.id +
                                        "' sees the state; goal images condition pixels policies "
                                        "only (evaluate it without --goal-images)");
          }
          const std::string side = std::to_string(arm.frame_size());
          if (image.width != arm.frame_size() || image.height != arm.frame_size()) {
            throw std::invalid_argument(
                where + ": goal image '" + file + "' is " + std::to_string(image.width) + "x" +
                std::to_string(image.height) + ", and policy '" + arm.info.id + "' sees " + side +
                "x" + side + " over_shoulder frames (`station render --camera over_shoulder --size " +
                side + "x" + side + "` makes one)");
          }
        }
      }
    }
  }
  return images;
}

std::string method_label(const policy::CheckpointInfo& info) {
  std::string label = policy::to_string(info.config.method);
  if (info.config.mode == policy::ObservationMode::kPixels) label += "-pixels";
  return label;
}

}  // namespace

bool EvalArm::takes(const std::string& conditioning) const {
  if (remote) return conditioning == "language" || remote->protocol == "octo" || remote->protocol == "openpi";
  return conditioning == "language" ? policy::takes_language(info.config.method)
                                    : policy::takes_goals(info.config.method);
}

bool EvalArm::sees_pixels() const {
  return remote || info.config.mode == policy::ObservationMode::kPixels;
}

EvalPlan make_plan(const EvalRequest& request) {
  EvalPlan plan;
  plan.request = request;
  plan.tasks = resolve_suite(request.suite);
  if (request.checkpoints.empty() && request.remote_policies.empty()) {
    throw std::invalid_argument("--policy: name at least one checkpoint (or --remote-policy)");
  }
  if (request.seeds < 1) throw std::invalid_argument("seeds: at least one per task is needed");
  if (request.conditionings.empty()) throw std::invalid_argument("--conditioning: none given");
  for (const std::string& c : request.conditionings) {
    if (c != "language" && c != "goal") {
      throw std::invalid_argument("--conditioning: expected language, goal or both, got '" + c + "'");
    }
  }
  if (!request.mode.empty() && request.mode != "state" && request.mode != "pixels") {
    throw std::invalid_argument("--mode: expected state or pixels, got '" + request.mode + "'");
  }
  for (const fs::path& checkpoint : request.checkpoints) {
    EvalArm arm{checkpoint, policy::read_checkpoint_info(checkpoint), "", std::nullopt};
    arm.method = method_label(arm.info);
    const std::string where = "--policy '" + checkpoint.string() + "' (" + arm.method + ")";
    const bool scene_in_suite = std::any_of(plan.tasks.begin(), plan.tasks.end(),
                                            [&](const SuiteTask& t) { return t.scene == arm.info.scene; });
    if (!scene_in_suite) {
      throw std::invalid_argument(where + ": trained on scene '" + arm.info.scene +
                                  "', and no task of the suite is in it");
    }
    const std::string mode = policy::to_string(arm.info.config.mode);
    if (!request.mode.empty() && mode != request.mode) {
      throw std::invalid_argument(where + ": a " + mode + " checkpoint, and --mode is " + request.mode);
    }
    if (request.conditionings.size() == 1 && !arm.takes(request.conditionings.front())) {
      throw std::invalid_argument(where + " does not take " + request.conditionings.front() +
                                  " conditioning");
    }
    for (const EvalArm& other : plan.arms) {
      if (other.info.id == arm.info.id) {
        throw std::invalid_argument("--policy: two checkpoints named '" + arm.info.id +
                                    "' (a policy is known by its file's stem): rename one of them");
      }
    }
    plan.arms.push_back(std::move(arm));
  }
  for (const std::string& spec : request.remote_policies) {
    EvalArm arm;
    arm.remote = parse_remote_policy(spec);
    arm.info.id = arm.remote->name;
    arm.method = "remote:" + arm.remote->name;
    const std::string where = "--remote-policy '" + spec + "'";
    if (!request.mode.empty() && request.mode != "pixels") {
      throw std::invalid_argument(where + ": a remote policy sees pixels, and --mode is " + request.mode);
    }
    if (request.conditionings.size() == 1 && !arm.takes(request.conditionings.front())) {
      throw std::invalid_argument(where + " (" + arm.remote->protocol + ") does not take " +
                                  request.conditionings.front() + " conditioning");
    }
    for (const EvalArm& other : plan.arms) {
      if (other.info.id == arm.info.id) {
        throw std::invalid_argument(where + ": a policy named '" + arm.info.id +
                                    "' is evaluated already: give it another with ,name=N");
      }
    }
    plan.arms.push_back(std::move(arm));
  }

  std::map<std::string, std::vector<std::string>> file_sentences, goal_images;
  const bool from_file = request.instructions != "task" && request.instructions != "paraphrases";
  if (from_file) {
    file_sentences = read_task_file("--instructions", request.instructions, "an instruction", plan.tasks);
  }
  if (!request.goal_images.empty()) {
    goal_images = read_goal_image_file(request.goal_images, plan.tasks, plan.arms, request.conditionings);
  }

  for (const SuiteTask& suite_task : plan.tasks) {
    std::vector<std::string> sentences = {suite_task.instruction};
    if (request.instructions == "paraphrases") {
      if (!suite_task.paraphrases.empty()) sentences = suite_task.paraphrases;
    } else if (from_file) {
      sentences = values_of(file_sentences, suite_task, sentences);
    }
    const std::vector<std::string> images = values_of(goal_images, suite_task, {});
    for (int s = 0; s < request.seeds; ++s) {
      const int group = plan.groups++;
      const std::uint64_t seed = request.first_seed + static_cast<std::uint64_t>(s);
      for (const std::string& conditioning : request.conditionings) {
        for (std::size_t a = 0; a < plan.arms.size(); ++a) {
          const EvalArm& arm = plan.arms[a];
          if (!arm.runs_scene(suite_task.scene) || !arm.takes(conditioning)) continue;
          const std::string instruction =
              conditioning == "language" ? sentences[static_cast<std::size_t>(s) % sentences.size()]
                                         : suite_task.instruction;
          const fs::path goal_image = conditioning == "goal" && !images.empty()
                                          ? fs::path(images[static_cast<std::size_t>(s) % images.size()])
                                          : fs::path();
          plan.episodes.push_back({static_cast<int>(plan.episodes.size()), group, suite_task,
                                   static_cast<int>(a), conditioning, seed, instruction, goal_image});
        }
      }
    }
  }
  if (plan.episodes.empty()) {
    throw std::invalid_argument("the plan has no episodes: no checkpoint takes a task of the suite "
                                "with the conditioning asked for");
  }
  const std::string shard = std::to_string(request.shard) + "/" + std::to_string(request.shards);
  if (request.shards < 1 || request.shard < 0 || request.shard >= request.shards) {
    throw std::invalid_argument("--shard " + shard + ": expected I/N with 0 <= I < N");
  }
  if (request.shard >= plan.groups) {
    throw std::invalid_argument("--shard " + shard + ": the plan has " + std::to_string(plan.groups) +
                                " groups of a task and seed, so this shard would run nothing; "
                                "use at most " + std::to_string(plan.groups) + " shards");
  }
  return plan;
}

std::pair<std::uint64_t, int> parse_seeds(const std::string& text, const std::string& what) {
  const auto dash = text.find('-');
  try {
    if (dash == std::string::npos || dash == 0) throw std::invalid_argument(text);
    std::size_t used_a = 0, used_b = 0;
    const unsigned long long a = std::stoull(text.substr(0, dash), &used_a);
    const unsigned long long b = std::stoull(text.substr(dash + 1), &used_b);
    if (used_a != dash || used_b != text.size() - dash - 1 || b < a || b - a >= 100000 ||
        !std::isdigit(static_cast<unsigned char>(text[0]))) {
      throw std::invalid_argument(text);
    }
    return {a, static_cast<int>(b - a + 1)};
  } catch (const std::exception&) {
    throw std::invalid_argument(what + ": expected a range A-B with A <= B (at most 100000 seeds), got '" +
                                text + "'");
  }
}

std::pair<int, int> parse_shard(const std::string& text) {
  const auto slash = text.find('/');
  try {
    if (slash == std::string::npos) throw std::invalid_argument(text);
    std::size_t used_i = 0, used_n = 0;
    const int i = std::stoi(text.substr(0, slash), &used_i);
    const int n = std::stoi(text.substr(slash + 1), &used_n);
    if (used_i != slash || used_n != text.size() - slash - 1 || i < 0 || n < 1 || i >= n ||
        n > 100000 || !std::isdigit(static_cast<unsigned char>(text[0]))) {
      throw std::invalid_argument(text);
    }
    return {i, n};
  } catch (const std::exception&) {
    throw std::invalid_argument("--shard: expected I/N with 0 <= I < N (the shard I of N, from "
                                "0), got '" + text + "'");
  }
}

nlohmann::json request_json(const EvalRequest& request) {
  std::vector<std::string> checkpoints;
  for (const fs::path& p : request.checkpoints) checkpoints.push_back(fs::absolute(p).string());
  return {{"run_id", request.run_id},
          {"suite", request.suite},
          {"checkpoints", checkpoints},
          {"remote_policies", request.remote_policies},
          {"conditionings", request.conditionings},
          {"first_seed", request.first_seed},
          {"seeds", request.seeds},
          {"instructions", request.instructions},
          {"goal_images", request.goal_images.empty() ? std::string()
                                                      : fs::absolute(request.goal_images).string()},
          {"mode", request.mode},
          {"shard", request.shard},
          {"shards", request.shards},
          {"physics", sim::to_string(request.physics)},
          {"inference", inference_json(request.inference)}};
}

EvalRequest request_from_json(const nlohmann::json& j) {
  EvalRequest r;
  try {
    r.run_id = j.at("run_id").get<std::string>();
    r.suite = j.at("suite").get<std::vector<std::string>>();
    for (const std::string& p : j.at("checkpoints").get<std::vector<std::string>>()) {
      r.checkpoints.emplace_back(p);
    }
    r.remote_policies = j.value("remote_policies", std::vector<std::string>());  // absent before them
    r.conditionings = j.at("conditionings").get<std::vector<std::string>>();
    r.first_seed = j.at("first_seed").get<std::uint64_t>();
    r.seeds = j.at("seeds").get<int>();
    r.instructions = j.at("instructions").get<std::string>();
    r.mode = j.at("mode").get<std::string>();
    r.goal_images = j.value("goal_images", std::string());  // absent in runs from before it
    r.shard = j.value("shard", 0);
    r.shards = j.value("shards", 1);
    r.physics = sim::parse_physics(j.value("physics", std::string("mujoco")));  // absent before it
    r.inference = inference_from_json(j.value("inference", nlohmann::json()));
  } catch (const sim::InputError& e) {
    throw std::invalid_argument(std::string("the run's request: ") + e.what());
  } catch (const nlohmann::json::exception& e) {
    throw std::invalid_argument(std::string("the run's request: ") + e.what());
  }
  return r;
}

}  // namespace tra::station::eval
