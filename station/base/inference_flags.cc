#include "base/inference_flags.h"

namespace tra::station {

std::set<std::string> with_inference(std::set<std::string> base, const std::set<std::string>& added) {
  base.insert(added.begin(), added.end());
  return base;
}

policy::InferenceOptions inference_options(const Args& args) {
  policy::InferenceOptions options;
  options.wordnet = !args.on("plain") && !args.on("no-wordnet");
  options.chain = !args.on("plain") && !args.on("no-chain");
  options.chain_options.clause_step_limit = static_cast<int>(
      args.integer("clause-steps", options.chain_options.clause_step_limit, 1, 100000));
  return options;
}

nlohmann::json inference_json(const policy::InferenceOptions& options) {
  return {{"wordnet", options.wordnet},
          {"chain", options.chain},
          {"clause_step_limit", options.chain_options.clause_step_limit}};
}

policy::InferenceOptions inference_from_json(const nlohmann::json& j) {
  policy::InferenceOptions options;
  if (!j.is_object()) {
    options.wordnet = options.chain = false;
    return options;
  }
  options.wordnet = j.value("wordnet", false);
  options.chain = j.value("chain", false);
  options.chain_options.clause_step_limit =
      j.value("clause_step_limit", options.chain_options.clause_step_limit);
  return options;
}

nlohmann::json plan_json(const policy::ClauseChainer& chain) {
  nlohmann::json events = nlohmann::json::array();
  for (const policy::PlanEvent& e : chain.events()) {
    events.push_back({{"step", e.step}, {"clause", e.clause}, {"text", e.text},
                      {"reason", e.reason}, {"left", e.left}, {"score", e.score}});
  }
  return {{"instruction", chain.plan().instruction},
          {"stages", chain.plan().stages},
          {"events", events}};
}

std::string describe(const policy::InferenceOptions& options) {
  if (!options.wordnet && !options.chain) return "plain";
  std::string out;
  if (options.wordnet) out = "wordnet";
  if (options.chain) {
    out += (out.empty() ? "" : ", ") + std::string("chained clauses (step limit ") +
           std::to_string(options.chain_options.clause_step_limit) + ")";
  }
  return out;
}

}  // namespace tra::station
