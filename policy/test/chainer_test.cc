// The clause chainer (policy/chainer.h) on made-up critics: when it switches, in which order,
// and where a clause's step limit stops it.

#include "policy/chainer.h"

#include <functional>
#include <map>

#include <gtest/gtest.h>

namespace tra::policy {
namespace {

// A critic whose answers are functions of the step and the sentence.
class CurveCritic final : public ClauseCritic {
 public:
  std::function<double(const std::string&)> reach = [](const std::string&) { return 0.0; };
  std::function<double(int, const std::string&)> outcome_at = [](int, const std::string&) {
    return 0.0;
  };
  std::function<bool(int)> open_at = [](int) { return true; };
  int now = 0;

  bool hand_open() override { return open_at(now); }

  std::vector<double> reachability(const std::vector<std::string>& clauses) override {
    std::vector<double> out;
    for (const auto& c : clauses) out.push_back(reach(c));
    return out;
  }
  std::vector<double> outcome(const std::vector<std::string>& sentences) override {
    std::vector<double> out;
    for (const auto& s : sentences) out.push_back(outcome_at(now, s));
    return out;
  }
};

InstructionPlan plan_of(std::vector<std::vector<std::string>> stages) {
  InstructionPlan p;
  p.instruction = "made up";
  p.stages = std::move(stages);
  return p;
}

const std::vector<std::string> kRivals = {"open the drawer", "close the drawer",
                                          "take the mushroom out"};

// runs `steps` steps and returns the clause acted on at each
std::vector<std::string> run(ClauseChainer& chainer, CurveCritic& critic, int steps) {
  std::vector<std::string> acted;
  for (int t = 0; t < steps; ++t) {
    critic.now = t;
    acted.push_back(chainer.step(t, critic));
  }
  return acted;
}

TEST(ClauseChainer, SwitchesWhenTheClausesOutcomeRanksFirstForItsStreak) {
  CurveCritic critic;
  // the drawer's outcome overtakes its rivals at step 10; close_drawer leads before that
  critic.outcome_at = [](int t, const std::string& s) {
    if (s == "open the drawer") return t >= 10 ? 0.9 : 0.1;
    if (s == "close the drawer") return 0.5;
    return 0.0;
  };
  ClauseChainer chainer(plan_of({{"open the drawer"}, {"take the mushroom out"}}), kRivals);
  const auto acted = run(chainer, critic, 20);
  EXPECT_EQ(acted[0], "open the drawer");
  EXPECT_EQ(acted[11], "open the drawer");
  EXPECT_EQ(acted[12], "take the mushroom out");  // ranked first at 10, 11 and 12
  ASSERT_EQ(chainer.events().size(), 2u);
  EXPECT_EQ(chainer.events()[0].reason, "start");
  EXPECT_EQ(chainer.events()[1].reason, "done");
  EXPECT_EQ(chainer.events()[1].step, 12);
  EXPECT_EQ(chainer.events()[1].left, "open the drawer");
  EXPECT_EQ(chainer.events()[1].text, "take the mushroom out");
  EXPECT_NEAR(chainer.events()[1].score, 0.4, 1e-12);
  EXPECT_FALSE(chainer.finished());
}

TEST(ClauseChainer, AFlickerShorterThanTheStreakDoesNotSwitch) {
  CurveCritic critic;
  critic.outcome_at = [](int t, const std::string& s) {
    if (s == "open the drawer") return t < 5 || t % 3 == 2 ? 0.1 : 0.9;  // two steps in three
    return 0.5;
  };
  ClauseChainer chainer(plan_of({{"open the drawer"}, {"take the mushroom out"}}), kRivals);
  const auto acted = run(chainer, critic, 60);
  EXPECT_EQ(acted.back(), "open the drawer");
  EXPECT_EQ(chainer.events().size(), 1u);
}

TEST(ClauseChainer, NoClauseIsDoneBeforeItsMinimumSteps) {
  CurveCritic critic;
  critic.outcome_at = [](int t, const std::string& s) {
    return s == "open the drawer" && t >= 2 ? 1.0 : 0.0;
  };
  ChainOptions options;
  options.min_clause_steps = 5;
  ClauseChainer chainer(plan_of({{"open the drawer"}, {"close the drawer"}}), kRivals, options);
  const auto acted = run(chainer, critic, 8);
  EXPECT_EQ(acted[4], "open the drawer");
  EXPECT_EQ(acted[5], "close the drawer");
}

TEST(ClauseChainer, NoClauseIsDoneWhileTheHandHoldsOn) {
  CurveCritic critic;
  critic.outcome_at = [](int t, const std::string& s) {
    return s == "put the mushroom in the drawer" && t >= 10 ? 0.8 : 0.1;
  };
  critic.open_at = [](int t) { return t < 3 || t >= 20; };  // grasped at 3, let go at 20
  ClauseChainer chainer(plan_of({{"put the mushroom in the drawer"}, {"close the drawer"}}),
                        {"open the drawer", "put the mushroom in the drawer", "close the drawer"});
  const auto acted = run(chainer, critic, 30);
  EXPECT_EQ(acted[21], "put the mushroom in the drawer");
  EXPECT_EQ(acted[22], "close the drawer");
}

TEST(ClauseChainer, RankingFirstWithoutRisingIsNotDone) {
  CurveCritic critic;  // the state looks like the clause's outcome from the start, and stays so
  critic.outcome_at = [](int, const std::string& s) { return s == "open the drawer" ? 0.6 : 0.5; };
  ChainOptions options;
  options.clause_step_limit = 40;
  ClauseChainer chainer(plan_of({{"open the drawer"}, {"close the drawer"}}), kRivals, options);
  const auto acted = run(chainer, critic, 41);
  EXPECT_EQ(acted[39], "open the drawer");
  EXPECT_EQ(acted[40], "close the drawer");
  EXPECT_EQ(chainer.events()[1].reason, "step limit");
}

TEST(ClauseChainer, AClearLeadCountsWithoutARiseOnlyWhenAskedFor) {
  CurveCritic critic;  // the outcome looked half done from the start and leads by 0.3
  critic.outcome_at = [](int, const std::string& s) { return s == "open the drawer" ? 0.7 : 0.4; };
  ChainOptions lead;
  lead.min_margin = 0.15;
  ClauseChainer chainer(plan_of({{"open the drawer"}, {"close the drawer"}}), kRivals, lead);
  const auto acted = run(chainer, critic, 8);
  EXPECT_EQ(acted[4], "open the drawer");
  EXPECT_EQ(acted[5], "close the drawer");  // its minimum steps, the streak long since met
  // by default the lead alone is not done: the state may only look like the clause's start
  ClauseChainer by_default(plan_of({{"open the drawer"}, {"close the drawer"}}), kRivals);
  const auto waited = run(by_default, critic, 40);
  EXPECT_EQ(waited[39], "open the drawer");
}

TEST(ClauseChainer, StopsAtAClausesStepLimitAndThenStaysOnTheLast) {
  CurveCritic critic;  // nothing ever looks done
  critic.outcome_at = [](int, const std::string& s) { return s == "close the drawer" ? 1.0 : 0.0; };
  ChainOptions options;
  options.clause_step_limit = 30;
  ClauseChainer chainer(plan_of({{"open the drawer"}, {"take the mushroom out"}}), kRivals, options);
  const auto acted = run(chainer, critic, 100);
  EXPECT_EQ(acted[29], "open the drawer");
  EXPECT_EQ(acted[30], "take the mushroom out");
  EXPECT_EQ(acted[99], "take the mushroom out");
  ASSERT_EQ(chainer.events().size(), 3u);
  EXPECT_EQ(chainer.events()[1].reason, "step limit");
  EXPECT_EQ(chainer.events()[2].reason, "step limit");
  EXPECT_EQ(chainer.events()[2].step, 60);
  EXPECT_EQ(chainer.events()[2].clause, -1);
  EXPECT_TRUE(chainer.finished());
}

TEST(ClauseChainer, TakesTheMostReachableClauseOfAStageFirst) {
  CurveCritic critic;
  critic.reach = [](const std::string& c) { return c == "put the corn on the plate" ? 0.8 : 0.2; };
  ClauseChainer chainer(
      plan_of({{"put the sushi on the plate", "put the corn on the plate", "put the banana on the plate"}}),
      {"put the sushi on the plate", "put the corn on the plate", "put the banana on the plate"});
  EXPECT_EQ(chainer.step(0, critic), "put the corn on the plate");
  EXPECT_TRUE(chainer.switched());
  EXPECT_EQ(chainer.step(1, critic), "put the corn on the plate");
  EXPECT_FALSE(chainer.switched());
  EXPECT_NEAR(chainer.events().front().score, 0.8, 1e-12);
}

TEST(ClauseChainer, ADoneClauseIsNoLongerARival) {
  CurveCritic critic;
  // once the sushi is on the plate, its sentence keeps the highest outcome; the corn's must beat
  // only the sentences not yet carried out
  critic.outcome_at = [](int t, const std::string& s) {
    if (s == "put the sushi on the plate") return t >= 6 ? 1.0 : 0.0;
    if (s == "put the corn on the plate") return t >= 20 ? 0.8 : 0.0;
    return 0.3;
  };
  critic.reach = [](const std::string& c) { return c == "put the sushi on the plate" ? 1.0 : 0.0; };
  ClauseChainer chainer(plan_of({{"put the sushi on the plate", "put the corn on the plate"}}),
                        {"put the sushi on the plate", "put the corn on the plate", "open the drawer"});
  run(chainer, critic, 40);
  ASSERT_EQ(chainer.events().size(), 3u);
  EXPECT_EQ(chainer.events()[1].step, 8);
  EXPECT_EQ(chainer.events()[2].step, 22);
  EXPECT_EQ(chainer.events()[2].reason, "done");
  EXPECT_TRUE(chainer.finished());
}

TEST(ClauseChainer, RefusesAnEmptyPlanAndZeroLimits) {
  EXPECT_THROW(ClauseChainer(plan_of({}), kRivals), std::invalid_argument);
  ChainOptions bad;
  bad.clause_step_limit = 0;
  EXPECT_THROW(ClauseChainer(plan_of({{"a"}}), kRivals, bad), std::invalid_argument);
}

}  // namespace
}  // namespace tra::policy
