#pragma once

#include <set>
#include <string>

#include <nlohmann/json.hpp>

#include "base/args.h"
#include "policy/policy.h"

namespace tra::station {

/// The flags of every command that runs a policy, on how it reads what it is told:
///   --plain            the method as trained: no WordNet, no chaining
///   --no-wordnet       unseen words stay unknown
///   --no-chain         composite instructions are read whole
///   --clause-steps N   a chained clause's step limit (ChainOptions::clause_step_limit)
inline const std::set<std::string> kInferenceFlags = {"clause-steps"};
inline const std::set<std::string> kInferenceSwitches = {"plain", "no-wordnet", "no-chain"};

/// `base` with kInferenceFlags (or kInferenceSwitches) added, for Args.
std::set<std::string> with_inference(std::set<std::string> base, const std::set<std::string>& added);

/// The options those flags give; the defaults without them. Throws std::invalid_argument
/// naming a flag out of range.
policy::InferenceOptions inference_options(const Args& args);

/// {"wordnet": bool, "chain": bool, "clause_step_limit": N}, and back; a missing object reads as
/// plain (runs recorded before these options were read their instructions plainly).
nlohmann::json inference_json(const policy::InferenceOptions& options);
policy::InferenceOptions inference_from_json(const nlohmann::json& j);
/// A chained plan as recordings, the WebSocket and eval results carry it: {"instruction",
/// "stages": [[clause, ...], ...], "events": [{"step", "clause", "text", "reason", "left",
/// "score"}, ...]}.
nlohmann::json plan_json(const policy::ClauseChainer& chain);

/// "plain", or what is on: "wordnet, chained clauses (step limit 80)".
std::string describe(const policy::InferenceOptions& options);

}  // namespace tra::station
