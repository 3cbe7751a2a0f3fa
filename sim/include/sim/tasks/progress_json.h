#pragma once

// The JSON form of a task's progress, one definition for every file, database and message that
// carries it: {"success": bool, "partial": number,
// "sub_goals": [{"description", "met", "why_not" (only when not met and known)}]}.
// nlohmann::json finds these by argument-dependent lookup: json(progress),
// j.get<TaskProgress>(), j.get<std::vector<SubGoal>>().

#include <nlohmann/json.hpp>

#include "sim/tasks/task.h"

namespace tra::sim {

inline void to_json(nlohmann::json& j, const SubGoal& goal) {
  j = {{"description", goal.description}, {"met", goal.met}};
  if (!goal.met && !goal.why_not.empty()) j["why_not"] = goal.why_not;
}

inline void from_json(const nlohmann::json& j, SubGoal& goal) {
  goal.description = j.at("description").get<std::string>();
  goal.met = j.at("met").get<bool>();
  goal.why_not = j.value("why_not", std::string());
}

inline void to_json(nlohmann::json& j, const TaskProgress& progress) {
  j = {{"success", progress.success},
       {"partial", progress.partial},
       {"sub_goals", progress.sub_goals}};
}

inline void from_json(const nlohmann::json& j, TaskProgress& progress) {
  progress.success = j.at("success").get<bool>();
  progress.partial = j.at("partial").get<double>();
  progress.sub_goals = j.at("sub_goals").get<std::vector<SubGoal>>();
}

}  // namespace tra::sim
