// How the commands that run a policy read its inference flags (base/inference_flags.h), and how
// a run stores them.

#include "base/inference_flags.h"

#include <gtest/gtest.h>

#include <string>
#include <vector>

namespace tra::station {
namespace {

policy::InferenceOptions read(std::vector<std::string> words) {
  words.insert(words.begin(), {"station", "eval"});
  std::vector<char*> argv;
  for (std::string& w : words) argv.push_back(w.data());
  const Args args(static_cast<int>(argv.size()), argv.data(), 2, kInferenceFlags,
                  kInferenceSwitches);
  return inference_options(args);
}

TEST(InferenceFlags, WordNetAndChainingAreOnAndWaypointsOffUntilAsked) {
  const policy::InferenceOptions defaults = read({});
  EXPECT_TRUE(defaults.wordnet);
  EXPECT_TRUE(defaults.chain);
  EXPECT_FALSE(defaults.waypoints);
  EXPECT_EQ(describe(defaults), "wordnet, chained clauses (step limit 80)");
  const policy::InferenceOptions asked = read({"--waypoints", "--no-wordnet", "--clause-steps", "30"});
  EXPECT_TRUE(asked.waypoints);
  EXPECT_FALSE(asked.wordnet);
  EXPECT_EQ(asked.chain_options.clause_step_limit, 30);
  EXPECT_EQ(describe(asked), "chained clauses (step limit 30), waypoints");
  const policy::InferenceOptions plain = read({"--plain", "--waypoints"});
  EXPECT_FALSE(plain.wordnet || plain.chain || plain.waypoints) << "--plain turns every reading off";
  EXPECT_EQ(describe(plain), "plain");
  EXPECT_THROW(read({"--clause-steps", "0"}), std::invalid_argument);
  EXPECT_DOUBLE_EQ(read({"--clause-lead", "0.15"}).chain_options.min_margin, 0.15);
  EXPECT_EQ(describe(read({"--clause-lead", "0.15"})), "wordnet, chained clauses (step limit 80, lead 0.15)");
  EXPECT_DOUBLE_EQ(defaults.chain_options.min_margin, 2.0);
  EXPECT_THROW(read({"--clause-lead", "-1"}), std::invalid_argument);
}

TEST(InferenceFlags, StoredOptionsReadBackAndARunWithoutThemReadsPlain) {
  const policy::InferenceOptions asked =
      read({"--waypoints", "--no-chain", "--clause-steps", "12", "--clause-lead", "0.4"});
  const policy::InferenceOptions back = inference_from_json(inference_json(asked));
  EXPECT_DOUBLE_EQ(back.chain_options.min_margin, 0.4);
  EXPECT_EQ(back.wordnet, asked.wordnet);
  EXPECT_EQ(back.chain, asked.chain);
  EXPECT_EQ(back.waypoints, asked.waypoints);
  EXPECT_EQ(back.chain_options.clause_step_limit, 12);
  // recorded before the options existed: everything off; before waypoints existed: no waypoints
  const policy::InferenceOptions old = inference_from_json(nlohmann::json());
  EXPECT_FALSE(old.wordnet || old.chain || old.waypoints);
  EXPECT_DOUBLE_EQ(inference_from_json({{"chain", true}}).chain_options.min_margin, 0.15)
      << "runs from before --clause-lead counted a lead of 0.15";
  const policy::InferenceOptions before_waypoints =
      inference_from_json({{"wordnet", true}, {"chain", true}, {"clause_step_limit", 80}});
  EXPECT_TRUE(before_waypoints.chain);
  EXPECT_FALSE(before_waypoints.waypoints);
}

}  // namespace
}  // namespace tra::station
