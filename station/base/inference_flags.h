#pragma once

#include <set>
#include <string>

#include <nlohmann/json.hpp>

#include "base/args.h"
#include "policy/policy.h"

namespace tra::station {

/// The flags of every command that runs a policy, on how it reads what it is told:
///   --plain            the method as trained: no WordNet, no chaining, no waypoints
///   --no-wordnet       unseen words stay unknown
///   --no-chain         composite instructions are read whole
///   --waypoints        goals are reached by way of waypoints (off by default)
///   --clause-steps N   a chained clause's step limit (ChainOptions::clause_step_limit)
///   --clause-lead M    the lead over its rivals by which a clause is done without a rise
///                      (ChainOptions::min_margin; the default 2: only a rise counts)
inline const std::set<std::string> kInferenceFlags = {"clause-steps", "clause-lead"};
inline const std::set<std::string> kInferenceSwitches = {"plain", "no-wordnet", "no-chain",
                                                           "waypoints"};

/// `base` with kInferenceFlags (or kInferenceSwitches) added, for Args.
std::set<std::string> with_inference(std::set<std::string> base, const std::set<std::string>& added);

/// The options those flags give; the defaults without them. Throws std::invalid_argument
/// naming a flag out of range.
policy::InferenceOptions inference_options(const Args& args);

/// {"wordnet": bool, "chain": bool, "clause_step_limit": N, "clause_lead": M, "waypoints": bool},
/// and back; a missing object reads as
/// plain (runs recorded before these options were read their instructions plainly).
nlohmann::json inference_json(const policy::InferenceOptions& options);
policy::InferenceOptions inference_from_json(const nlohmann::json& j);
/// The plan a policy carries out, as recordings, the WebSocket and eval results carry it:
/// {"kind": "clauses" (a chained instruction) or "waypoints" (a goal), "instruction" ("" for a
/// goal), "stages": [[text, ...], ...], "events": [{"step", "clause", "text", "reason", "left",
/// "score"}, ...]}; null when it carries out none.
nlohmann::json plan_json(const policy::Policy& policy);

/// "plain", or what is on: "wordnet, chained clauses (step limit 80), waypoints", with the
/// clause lead where one counts ("chained clauses (step limit 80, lead 0.15)").
std::string describe(const policy::InferenceOptions& options);

}  // namespace tra::station
