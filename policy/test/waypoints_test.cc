// Waypoint planning for goals (policy/waypoints.h) on hand-made critics: which in-between goal
// it picks, when it goes straight, how it chains stages, and when the planner moves on.

#include "policy/waypoints.h"

#include <stdexcept>

#include <gtest/gtest.h>

namespace tra::policy {
namespace {

// Three candidates: 0 "corn on the plate", 1 "sushi in the pot", 2 "drawer open"; the goal has
// corn and sushi both where they go. Logits run as a trained critic's would: high where the
// target lies soon in the source's future.
constexpr double kNear = 8.0, kFar = 0.0;

std::vector<std::vector<double>> two_stage_between() {
  //            corn   sushi  drawer goal
  return {{kFar, 4.0, kFar, kNear},   // from corn on the plate, the goal is one stage away
          {4.0, kFar, kFar, 6.0},     // from sushi in the pot, the goal is a little farther
          {kFar, kFar, kFar, kFar}};  // the drawer open leads nowhere near it
}

TEST(PlanWaypoints, PicksTheInBetweenGoalWhenTheGoalIsFarFromNow) {
  const std::vector<double> now = {kNear, kNear, 5.0, kFar};
  const WaypointPath path = plan_waypoints(now, two_stage_between(), {});
  ASSERT_EQ(path.waypoints, std::vector<int>({0}));
  EXPECT_LT(path.cost + 0.5, path.direct_cost);
}

TEST(PlanWaypoints, GoesStraightWhenTheGoalIsNearOrThePathBeatsItByLessThanTheMargin) {
  const std::vector<double> near_goal = {kNear, kNear, 5.0, 10.0};
  EXPECT_TRUE(plan_waypoints(near_goal, two_stage_between(), {}).waypoints.empty());
  // the path through the corn is cheaper, but not by the margin asked for
  const std::vector<double> now = {kNear, kNear, 5.0, kFar};
  const WaypointPath through = plan_waypoints(now, two_stage_between(), {});
  WaypointOptions strict;
  strict.direct_margin = through.direct_cost - through.cost + 0.01;
  const WaypointPath straight = plan_waypoints(now, two_stage_between(), strict);
  EXPECT_TRUE(straight.waypoints.empty());
  EXPECT_DOUBLE_EQ(straight.cost, straight.direct_cost);
}

TEST(PlanWaypoints, ChainsStagesByTheShortestPathWithinTheWaypointLimit) {
  // now -> 0 -> 1 -> goal: only candidate 1 leads to the goal, only 0 is near now
  const std::vector<std::vector<double>> between = {
      {kFar, kNear, kFar, kFar}, {kFar, kFar, kFar, kNear}, {kFar, kFar, kFar, kFar}};
  const std::vector<double> now = {kNear, kFar, kFar, kFar};
  EXPECT_EQ(plan_waypoints(now, between, {}).waypoints, std::vector<int>({0, 1}));
  WaypointOptions one;
  one.max_waypoints = 1;
  const WaypointPath single = plan_waypoints(now, between, one);
  ASSERT_LE(single.waypoints.size(), 1u);
  EXPECT_NE(single.waypoints, std::vector<int>({0}));  // 0 alone does not lead to the goal
}

TEST(PlanWaypoints, LeavesOutTheCandidatesSkipped) {
  const std::vector<double> now = {kNear, kNear, 5.0, kFar};
  const WaypointPath path = plan_waypoints(now, two_stage_between(), {}, {true, false, false});
  EXPECT_EQ(path.waypoints, std::vector<int>({1}));
}

TEST(PlanWaypoints, RefusesSizesThatDisagreeNamingThem) {
  try {
    plan_waypoints({1.0, 2.0}, two_stage_between(), {});
    FAIL() << "expected a refusal";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("2 logits"), std::string::npos) << e.what();
  }
  EXPECT_THROW(plan_waypoints({1, 2, 3, 4}, {{1, 2, 3}}, {}), std::invalid_argument);
}

const std::vector<std::string> kLabels = {"corn on the plate", "sushi in the pot", "drawer open"};

TEST(WaypointPlanner, HeadsForTheWaypointUntilItIsReachedThenForTheGoal) {
  WaypointOptions options;
  options.replan_every = 5;
  WaypointPlanner planner(options);
  // the arm puts the corn on the plate; from step 12 the state is candidate 0
  int asked = 0;
  auto graph_at = [&](int t) {
    return [&asked, t] {
      ++asked;
      if (t < 12) return WaypointGraph{kLabels, {kNear, kNear, 5.0, kFar}, two_stage_between(), {}};
      return WaypointGraph{
          kLabels, {14.0, 4.0, kFar, kNear}, two_stage_between(), {true, false, false}};
    };
  };
  std::vector<int> targets;
  for (int t = 0; t < 20; ++t) targets.push_back(planner.step(t, graph_at(t)));
  EXPECT_EQ(asked, 4);  // steps 0, 5, 10, 15
  for (int t = 0; t < 15; ++t) EXPECT_EQ(targets[t], 0) << "step " << t;
  // corn left out, and from where it is the goal is near
  for (int t = 15; t < 20; ++t) EXPECT_EQ(targets[t], -1) << "step " << t;
  const auto& events = planner.events();
  ASSERT_EQ(events.size(), 2u);
  EXPECT_EQ(events[0].reason, "start");
  EXPECT_EQ(events[0].text, "corn on the plate");
  EXPECT_EQ(events[1].step, 15);
  EXPECT_EQ(events[1].reason, "reached");
  EXPECT_EQ(events[1].left, "corn on the plate");
  EXPECT_EQ(events[1].text, WaypointPlanner::kGoalLabel);
  EXPECT_EQ(planner.stages(), (std::vector<std::vector<std::string>>{{"the goal"}}));
}

TEST(WaypointPlanner, AWaypointGoneFromTheCandidatesIsReachedAndNeverTakenAgain) {
  WaypointOptions options;
  options.replan_every = 1;
  WaypointPlanner planner(options);
  // from step 3 the corn candidate is gone (made from the state now, the corn is where the goal
  // has it); later the graph offers it again, as near as before
  auto graph_at = [](int t) {
    return [t] {
      if (t >= 3 && t < 6) {
        return WaypointGraph{{"sushi in the pot", "drawer open"},
                             {kNear, 5.0, kFar},
                             {{kFar, kFar, 6.0}, {kFar, kFar, kFar}},
                             {}};
      }
      return WaypointGraph{kLabels, {kNear, kNear, 5.0, kFar}, two_stage_between(), {}};
    };
  };
  std::vector<int> targets;
  for (int t = 0; t < 8; ++t) targets.push_back(planner.step(t, graph_at(t)));
  EXPECT_EQ(targets[0], 0);
  EXPECT_EQ(targets[3], 0);  // the sushi, first of the smaller graph
  EXPECT_EQ(planner.target(), "sushi in the pot");
  ASSERT_GE(planner.events().size(), 2u);
  EXPECT_EQ(planner.events()[1].reason, "reached");
  EXPECT_EQ(planner.events()[1].left, "corn on the plate");
  for (const auto& e : planner.events()) {
    if (e.step > 0) {
      EXPECT_NE(e.text, "corn on the plate") << "step " << e.step;
    }
  }
}

TEST(WaypointPlanner, AGoalNearFromTheStartIsHeadedForStraightAway) {
  WaypointPlanner planner;
  EXPECT_EQ(planner.step(
                0,
                [] {
                  return WaypointGraph{kLabels, {kNear, kNear, 5.0, 12.0}, two_stage_between(), {}};
                }),
            -1);
  ASSERT_EQ(planner.events().size(), 1u);
  EXPECT_EQ(planner.events()[0].reason, "start");
  EXPECT_TRUE(planner.switched());
  EXPECT_EQ(planner.step(1, [] { return WaypointGraph{}; }), -1);  // not asked: no replan
  EXPECT_FALSE(planner.switched());
}

TEST(WaypointPlanner, RefusesOptionsOutOfRangeAndFlagsOfAnotherSize) {
  WaypointOptions never;
  never.replan_every = 0;
  EXPECT_THROW(WaypointPlanner{never}, std::invalid_argument);
  WaypointPlanner planner;
  EXPECT_THROW(
      planner.step(
          0,
          [] {
            return WaypointGraph{kLabels, {kNear, kNear, 5.0, 12.0}, two_stage_between(), {true}};
          }),
      std::invalid_argument);
}

}  // namespace
}  // namespace tra::policy
