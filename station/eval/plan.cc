#include "eval/plan.h"

#include <algorithm>
#include <fstream>
#include <map>
#include <stdexcept>

#include "policy/config.h"

namespace tra::station::eval {

namespace {

namespace fs = std::filesystem;

// --instructions FILE: task -> sentences, the task named by its id or as SCENE:TASK
std::map<std::string, std::vector<std::string>> read_instruction_file(
    const fs::path& path, const std::vector<SuiteTask>& tasks) {
  std::ifstream in(path);
  if (!in) throw std::invalid_argument("--instructions '" + path.string() + "': cannot read it");
  std::map<std::string, std::vector<std::string>> sentences;
  std::string line;
  for (int number = 1; std::getline(in, line); ++number) {
    if (!line.empty() && line.back() == '\r') line.pop_back();
    if (line.empty() || line.front() == '#') continue;
    const auto tab = line.find('\t');
    const std::string where = "--instructions '" + path.string() + "': line " + std::to_string(number);
    if (tab == std::string::npos || tab == 0 || tab + 1 == line.size()) {
      throw std::invalid_argument(where + ": expected a task id, a tab and an instruction");
    }
    const std::string task = line.substr(0, tab);
    const bool known = std::any_of(tasks.begin(), tasks.end(), [&](const SuiteTask& t) {
      return t.task == task || t.scene + ":" + t.task == task;
    });
    if (!known) throw std::invalid_argument(where + ": the suite has no task '" + task + "'");
    sentences[task].push_back(line.substr(tab + 1));
  }
  return sentences;
}

std::string method_label(const policy::CheckpointInfo& info) {
  std::string label = policy::to_string(info.config.method);
  if (info.config.mode == policy::ObservationMode::kPixels) label += "-pixels";
  return label;
}

bool takes(const policy::CheckpointInfo& info, const std::string& conditioning) {
  return conditioning == "language" ? policy::takes_language(info.config.method)
                                    : policy::takes_goals(info.config.method);
}

}  // namespace

EvalPlan make_plan(const EvalRequest& request) {
  EvalPlan plan;
  plan.request = request;
  plan.tasks = resolve_suite(request.suite);
  if (request.checkpoints.empty()) throw std::invalid_argument("--policy: name at least one checkpoint");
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
    EvalArm arm{checkpoint, policy::read_checkpoint_info(checkpoint), ""};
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
    if (request.conditionings.size() == 1 && !takes(arm.info, request.conditionings.front())) {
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

  std::map<std::string, std::vector<std::string>> file_sentences;
  const bool from_file = request.instructions != "task" && request.instructions != "paraphrases";
  if (from_file) file_sentences = read_instruction_file(request.instructions, plan.tasks);

  for (const SuiteTask& suite_task : plan.tasks) {
    std::vector<std::string> sentences = {suite_task.instruction};
    if (request.instructions == "paraphrases") {
      if (!suite_task.paraphrases.empty()) sentences = suite_task.paraphrases;
    } else if (from_file) {
      for (const std::string& key : {suite_task.task, suite_task.scene + ":" + suite_task.task}) {
        if (file_sentences.count(key)) sentences = file_sentences.at(key);
      }
    }
    for (int s = 0; s < request.seeds; ++s) {
      const int group = plan.groups++;
      const std::uint64_t seed = request.first_seed + static_cast<std::uint64_t>(s);
      for (const std::string& conditioning : request.conditionings) {
        for (std::size_t a = 0; a < plan.arms.size(); ++a) {
          const EvalArm& arm = plan.arms[a];
          if (arm.info.scene != suite_task.scene || !takes(arm.info, conditioning)) continue;
          const std::string instruction =
              conditioning == "language" ? sentences[static_cast<std::size_t>(s) % sentences.size()]
                                         : suite_task.instruction;
          plan.episodes.push_back({static_cast<int>(plan.episodes.size()), group, suite_task,
                                   static_cast<int>(a), conditioning, seed, instruction});
        }
      }
    }
  }
  if (plan.episodes.empty()) {
    throw std::invalid_argument("the plan has no episodes: no checkpoint takes a task of the suite "
                                "with the conditioning asked for");
  }
  return plan;
}

nlohmann::json request_json(const EvalRequest& request) {
  std::vector<std::string> checkpoints;
  for (const fs::path& p : request.checkpoints) checkpoints.push_back(fs::absolute(p).string());
  return {{"run_id", request.run_id},
          {"suite", request.suite},
          {"checkpoints", checkpoints},
          {"conditionings", request.conditionings},
          {"first_seed", request.first_seed},
          {"seeds", request.seeds},
          {"instructions", request.instructions},
          {"mode", request.mode}};
}

EvalRequest request_from_json(const nlohmann::json& j) {
  EvalRequest r;
  try {
    r.run_id = j.at("run_id").get<std::string>();
    r.suite = j.at("suite").get<std::vector<std::string>>();
    for (const std::string& p : j.at("checkpoints").get<std::vector<std::string>>()) {
      r.checkpoints.emplace_back(p);
    }
    r.conditionings = j.at("conditionings").get<std::vector<std::string>>();
    r.first_seed = j.at("first_seed").get<std::uint64_t>();
    r.seeds = j.at("seeds").get<int>();
    r.instructions = j.at("instructions").get<std::string>();
    r.mode = j.at("mode").get<std::string>();
  } catch (const nlohmann::json::exception& e) {
    throw std::invalid_argument(std::string("the run's request: ") + e.what());
  }
  return r;
}

}  // namespace tra::station::eval
