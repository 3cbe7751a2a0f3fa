#include "base/inference_flags.h"

#include <sstream>

namespace tra::station {

std::set<std::string> with_inference(std::set<std::string> base, const std::set<std::string>& added) {
  base.insert(added.begin(), added.end());
  return base;
}

policy::InferenceOptions inference_options(const Args& args) {
  policy::InferenceOptions options;
  options.wordnet = !args.on("plain") && !args.on("no-wordnet");
  options.chain = !args.on("plain") && !args.on("no-chain");
  options.waypoints = !args.on("plain") && args.on("waypoints");
  options.chain_options.clause_step_limit = static_cast<int>(
      args.integer("clause-steps", options.chain_options.clause_step_limit, 1, 100000));
  if (args.has("clause-lead")) {
    options.chain_options.min_margin = parse_real_flag(
        "clause-lead", args.text("clause-lead"), 0.0, 2.0, "a cosine lead in [0, 2]");
  }
  return options;
}

nlohmann::json inference_json(const policy::InferenceOptions& options) {
  return {{"wordnet", options.wordnet},
          {"chain", options.chain},
          {"clause_step_limit", options.chain_options.clause_step_limit},
          {"clause_lead", options.chain_options.min_margin},
          {"waypoints", options.waypoints}};
}

policy::InferenceOptions inference_from_json(const nlohmann::json& j) {
  policy::InferenceOptions options;
  if (!j.is_object()) {
    options.wordnet = options.chain = options.waypoints = false;
    return options;
  }
  options.wordnet = j.value("wordnet", false);
  options.chain = j.value("chain", false);
  options.waypoints = j.value("waypoints", false);
  options.chain_options.clause_step_limit =
      j.value("clause_step_limit", options.chain_options.clause_step_limit);
  // runs from before the flag existed counted a lead of 0.15 as done
  options.chain_options.min_margin = j.value("clause_lead", 0.15);
  return options;
}

nlohmann::json plan_json(const policy::Policy& policy) {
  auto events_of = [](const std::vector<policy::PlanEvent>& events) {
    nlohmann::json out = nlohmann::json::array();
    for (const policy::PlanEvent& e : events) {
      out.push_back({{"step", e.step}, {"clause", e.clause}, {"text", e.text},
                     {"reason", e.reason}, {"left", e.left}, {"score", e.score}});
    }
    return out;
  };
  if (const policy::ClauseChainer* chain = policy.chain()) {
    return {{"kind", "clauses"},
            {"instruction", chain->plan().instruction},
            {"stages", chain->plan().stages},
            {"events", events_of(chain->events())}};
  }
  if (const policy::WaypointPlanner* waypoints = policy.waypoints()) {
    return {{"kind", "waypoints"},
            {"instruction", ""},
            {"stages", waypoints->stages()},
            {"events", events_of(waypoints->events())}};
  }
  return nullptr;
}

std::string describe(const policy::InferenceOptions& options) {
  if (!options.wordnet && !options.chain && !options.waypoints) return "plain";
  std::string out;
  if (options.wordnet) out = "wordnet";
  if (options.chain) {
    out += (out.empty() ? "" : ", ") + std::string("chained clauses (step limit ") +
           std::to_string(options.chain_options.clause_step_limit);
    // a lead counted as done without a rise (below 2, where any lead could count)
    if (options.chain_options.min_margin < 2.0) {
      std::ostringstream lead;
      lead << ", lead " << options.chain_options.min_margin;
      out += lead.str();
    }
    out += ")";
  }
  if (options.waypoints) out += (out.empty() ? "" : ", ") + std::string("waypoints");
  return out;
}

}  // namespace tra::station
