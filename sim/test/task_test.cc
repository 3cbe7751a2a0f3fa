#include "sim/tasks/task.h"

#include <cmath>
#include <fstream>

#include <gtest/gtest.h>

#include "sim/base/error.h"
#include "sim/episodes/episode.h"
#include "sim/physics/world.h"
#include "sim/tasks/expert.h"

namespace tra::sim {
namespace {

Predicate leaf(Predicate::Type type, std::string object, std::string target = "") {
  Predicate p;
  p.type = type;
  p.object = std::move(object);
  p.target = std::move(target);
  return p;
}

Predicate group(Predicate::Type type, std::vector<Predicate> children) {
  Predicate p;
  p.type = type;
  p.children = std::move(children);
  return p;
}

Task task_with(const World& world, Predicate success) {
  Task t;
  t.id = "hand_built";
  t.scene = world.scene().name;
  t.success = std::move(success);
  return t;
}

constexpr Action kStayOpen = {0, 0, 0, 0, 0, 0, 1};

// lets the physics run with the arm still at home: what was put down settles (or falls)
void settle(World& world, int control_steps = 5) {
  for (int i = 0; i < control_steps; ++i) world.step(kStayOpen);
}

// whether the predicate holds now, measured from the world's current state as the start
bool holds(const World& world, const Predicate& p, std::string* why_not = nullptr) {
  return goal_holds(p, world, start_positions(world), why_not);
}

// the monitor's verdict after it has watched the world (unchanged) for `updates` more updates
TaskProgress keep_watching(TaskMonitor& monitor, const World& world, int updates) {
  TaskProgress progress;
  for (int i = 0; i < updates; ++i) progress = monitor.update(world);
  return progress;
}

// a new monitor's verdict after it has watched the world (unchanged) for `updates` updates
TaskProgress watch(const World& world, const Predicate& p, int updates = kSettledSteps) {
  TaskMonitor monitor(task_with(world, p), world);
  return keep_watching(monitor, world, updates);
}

double speed_of(const World& world, const std::string& body_name) {
  const int body = mj_name2id(world.model(), mjOBJ_BODY, body_name.c_str());
  mjtNum v[6];
  mj_objectVelocity(world.model(), world.data(), mjOBJ_BODY, body, v, 0);
  return Eigen::Vector3d(v[3], v[4], v[5]).norm();
}

// a table spot at least `clearance` from every movable object but `except`
Eigen::Vector3d clear_spot(const World& world, const std::string& except, double z) {
  for (double x = 0.16; x <= 0.42; x += 0.02) {
    for (double y = -0.14; y <= 0.22; y += 0.02) {
      bool clear = true;
      for (const auto& o : world.scene().objects) {
        if (o.name == except || !o.movable()) continue;
        const auto p = world.object_pose(o.name).position_m;
        clear = clear && (p.head<2>() - Eigen::Vector2d(x, y)).norm() > o.radius_m + 0.04;
      }
      if (clear) return {x, y, z};
    }
  }
  ADD_FAILURE() << "no clear spot on the table";
  return {0.2, 0.0, z};
}

// a spot on the table's top for an object's origin: its base rests at z = -0.08
Eigen::Vector3d on_table(const World& world, const std::string& object) {
  return clear_spot(world, object, -0.079);
}

// steps the task's expert until its phase reads `phase_prefix` (or it finishes), without a reset
void run_expert_until(World& world, ScriptedExpert& expert, const std::string& phase_prefix) {
  for (int i = 0; i < 200 && !expert.finished(); ++i) {
    const Action a = expert.act(world);
    if (expert.phase().rfind(phase_prefix, 0) == 0 || expert.finished()) return;
    world.step(a);
  }
}

class SemanticSceneTest : public ::testing::Test {
 protected:
  World world_{load_scene("semantic_generalization")};
  const Predicate sushi_in_bowl_ = leaf(Predicate::Type::kInside, "sushi", "bowl");
};

TEST_F(SemanticSceneTest, InsideHoldsForAnObjectRestingInTheBowl) {
  const World::SiteVolume bowl = world_.site_volume("bowl_region");
  world_.place_object("mushroom", bowl.center);
  settle(world_);
  const Predicate p = leaf(Predicate::Type::kInside, "mushroom", "bowl");
  std::string why;
  EXPECT_TRUE(holds(world_, p, &why)) << why;
  world_.place_object("mushroom", on_table(world_, "mushroom"));
  settle(world_);
  EXPECT_FALSE(holds(world_, p, &why));
  EXPECT_EQ(why, "mushroom is not inside bowl");
}

TEST_F(SemanticSceneTest, AnObjectInMidAirOverTheBowlIsNotInIt) {
  const World::SiteVolume bowl = world_.site_volume("bowl_region");
  // just above the floor, not yet fallen: in the volume, but touching nothing and not at rest
  world_.place_object("sushi", bowl.center - Eigen::Vector3d(0, 0, bowl.half_size.z() - 0.01));
  world_.step(kStayOpen);
  std::string why;
  world_.place_object("sushi", bowl.center + Eigen::Vector3d(0, 0, 0.15));
  EXPECT_FALSE(holds(world_, sushi_in_bowl_, &why));
  EXPECT_EQ(why, "sushi is not inside bowl");
}

TEST_F(SemanticSceneTest, AnObjectOnTheRimIsNotInside) {
  const World::SiteVolume bowl = world_.site_volume("bowl_region");
  // the sushi's middle on the rim (7.7 cm out, its base on the rim's top): inside the old
  // region box, whose corners reached past the round rim
  const Eigen::Vector3d rim = bowl.center + Eigen::Vector3d(0.055, 0.055, bowl.half_size.z());
  world_.place_object("sushi", rim);
  std::string why;
  EXPECT_FALSE(holds(world_, sushi_in_bowl_, &why));
  EXPECT_EQ(why, "sushi is not inside bowl");
  const Eigen::Vector3d local = bowl.rotation.transpose() * (rim - bowl.center);
  EXPECT_TRUE(local.head<2>().cwiseAbs().maxCoeff() < 0.0608) << "no longer a state the box passed";
  // the good counterpart: dropped into the middle, it rests on the floor
  world_.place_object("sushi", bowl.center);
  settle(world_);
  EXPECT_TRUE(holds(world_, sushi_in_bowl_, &why)) << why;
}

TEST_F(SemanticSceneTest, AnUpturnedBowlOverAnObjectDoesNotContainIt) {
  const Eigen::Vector3d spot = world_.object_pose("bowl").position_m;
  world_.place_object("sushi", spot + Eigen::Vector3d(0, 0, 0.002));
  world_.place_object("bowl", spot + Eigen::Vector3d(0, 0, 0.052),
                      Eigen::Quaterniond(Eigen::AngleAxisd(M_PI, Eigen::Vector3d::UnitX())));
  settle(world_);
  std::string why;
  EXPECT_FALSE(holds(world_, sushi_in_bowl_, &why));
  EXPECT_EQ(why, "bowl is not upright");
  // the same spot with the bowl upright holds
  world_.place_object("bowl", spot);
  world_.place_object("sushi", world_.site_volume("bowl_region").center);
  settle(world_);
  EXPECT_TRUE(holds(world_, sushi_in_bowl_, &why)) << why;
}

TEST_F(SemanticSceneTest, AnObjectStackedOnAnotherOnThePlateIsNotOnThePlate) {
  const Eigen::Vector3d plate = world_.object_pose("plate").position_m;
  const Predicate mushroom_on_plate = leaf(Predicate::Type::kOn, "mushroom", "plate");
  const Predicate sushi_on_plate = leaf(Predicate::Type::kOn, "sushi", "plate");
  // side by side, both rest on the plate
  const Eigen::Quaterniond turned(Eigen::AngleAxisd(0.3, Eigen::Vector3d::UnitZ()));
  world_.place_object("sushi", plate + Eigen::Vector3d(0, 0, 0.009), turned);
  world_.place_object("mushroom", plate + Eigen::Vector3d(0, 0.045, 0.009), turned);
  settle(world_);
  std::string why;
  EXPECT_TRUE(holds(world_, sushi_on_plate, &why)) << why;
  EXPECT_TRUE(holds(world_, mushroom_on_plate, &why)) << why;
  // the mushroom on the sushi: over the plate, resting on it through the sushi only
  world_.place_object("mushroom", plate + Eigen::Vector3d(0, 0, 0.009 + 0.0235), turned);
  settle(world_);
  EXPECT_TRUE(holds(world_, sushi_on_plate, &why)) << why;
  EXPECT_FALSE(holds(world_, mushroom_on_plate, &why));
  EXPECT_EQ(why, "mushroom does not rest on plate's top");
}

TEST_F(SemanticSceneTest, OnAPlateNeedsTheObjectOverItsTop) {
  const Predicate p = leaf(Predicate::Type::kOn, "sushi", "plate");
  const World::SiteVolume plate = world_.site_volume("plate_region");
  world_.place_object("sushi", plate.center + Eigen::Vector3d(plate.half_size.x() + 0.04, 0,
                                                              -plate.half_size.z() - 0.008));
  settle(world_);
  std::string why;
  EXPECT_FALSE(holds(world_, p, &why));
  EXPECT_EQ(why.rfind("sushi is not over plate", 0), 0u) << why;
}

TEST_F(SemanticSceneTest, InAreaNeedsTheObjectOnTheTableInTheBox) {
  Predicate p = leaf(Predicate::Type::kInArea, "corn");
  const Eigen::Vector3d spot = on_table(world_, "corn");
  p.area = {{spot.x() - 0.04, spot.x() + 0.04}, {spot.y() - 0.04, spot.y() + 0.04}, {-0.1, -0.04}};
  world_.place_object("corn", spot);
  settle(world_);
  std::string why;
  EXPECT_TRUE(holds(world_, p, &why)) << why;
  world_.place_object("corn", spot + Eigen::Vector3d(0.1, 0, 0));
  EXPECT_FALSE(holds(world_, p, &why));
  EXPECT_NE(why.find("corn is not in the area"), std::string::npos) << why;
}

TEST_F(SemanticSceneTest, AnObjectSunkIntoTheTableIsNotInTheArea) {
  Predicate p = leaf(Predicate::Type::kInArea, "corn");
  const Eigen::Vector3d spot = on_table(world_, "corn");
  p.area = {{spot.x() - 0.04, spot.x() + 0.04}, {spot.y() - 0.04, spot.y() + 0.04}, {-0.1, -0.04}};
  // its base 7 mm into the table top, still and touching it: the state itself, not one that the
  // physics would push back out (MuJoCo 2.2's box-box contact reports half that depth)
  world_.place_object("corn", spot - Eigen::Vector3d(0, 0, 0.008));
  std::string why;
  EXPECT_FALSE(holds(world_, p, &why));
  EXPECT_EQ(why.rfind("corn is sunk into table", 0), 0u) << why;
  // set down on the top it rests there
  world_.place_object("corn", spot);
  settle(world_);
  EXPECT_TRUE(holds(world_, p, &why)) << why;
}

TEST_F(SemanticSceneTest, AnObjectThroughTheBowlsWallOrFloorIsNotInIt) {
  const World::SiteVolume bowl = world_.site_volume("bowl_region");
  const Eigen::Vector3d floor_top = bowl.center - Eigen::Vector3d(0, 0, bowl.half_size.z());
  // its middle over the floor 5.8 cm out (the region reaches 7 cm), its end through the wall
  world_.place_object("sushi", floor_top + Eigen::Vector3d(0.058, 0, 0));
  ASSERT_TRUE(bowl.contains(object_centre(world_, "sushi"))) << "not a state the region passes";
  std::string why;
  EXPECT_FALSE(holds(world_, sushi_in_bowl_, &why));
  EXPECT_EQ(why.rfind("sushi is sunk into bowl", 0), 0u) << why;
  // in the middle, its base level with the bowl's underside: the 6 mm floor runs through it
  world_.place_object("sushi", floor_top - Eigen::Vector3d(0, 0, 0.006));
  ASSERT_TRUE(bowl.contains(object_centre(world_, "sushi"))) << "not a state the region passes";
  EXPECT_FALSE(holds(world_, sushi_in_bowl_, &why));
  EXPECT_EQ(why.rfind("sushi is sunk into bowl", 0), 0u) << why;
  // dropped into the middle, it rests on the floor
  world_.place_object("sushi", bowl.center);
  settle(world_);
  EXPECT_TRUE(holds(world_, sushi_in_bowl_, &why)) << why;
}

TEST_F(SemanticSceneTest, DisplacedMeasuresAlongTheDirectionFromTheStart) {
  Predicate p = leaf(Predicate::Type::kDisplaced, "banana");
  p.direction = {0.0, -1.0};
  p.value = 0.06;
  world_.place_object("banana", {0.3, 0.1, -0.079});
  settle(world_);
  TaskMonitor monitor(task_with(world_, p), world_);
  EXPECT_FALSE(monitor.update(world_).sub_goals[0].met);
  world_.place_object("banana", {0.3, 0.03, -0.079});  // 7 cm to the right
  settle(world_);
  EXPECT_TRUE(monitor.update(world_).sub_goals[0].met);
  world_.place_object("banana", {0.3, 0.17, -0.079});  // 7 cm to the left
  settle(world_);
  EXPECT_FALSE(monitor.update(world_).sub_goals[0].met);
}

TEST_F(SemanticSceneTest, AllReportsEachSubGoalAndThePartialFraction) {
  const Predicate p = group(Predicate::Type::kAll, {leaf(Predicate::Type::kInside, "sushi", "bowl"),
                                                    leaf(Predicate::Type::kInside, "corn", "bowl"),
                                                    leaf(Predicate::Type::kOn, "banana", "plate")});
  world_.place_object("sushi", world_.site_volume("bowl_region").center);
  world_.place_object("corn", on_table(world_, "corn"));
  world_.place_object("banana", on_table(world_, "banana"));
  settle(world_);
  const TaskProgress progress = watch(world_, p);
  EXPECT_FALSE(progress.success);
  ASSERT_EQ(progress.sub_goals.size(), 3u);
  EXPECT_TRUE(progress.sub_goals[0].met);
  EXPECT_FALSE(progress.sub_goals[1].met);
  EXPECT_EQ(progress.sub_goals[1].why_not, "corn is not inside bowl");
  EXPECT_FALSE(progress.sub_goals[2].met);
  EXPECT_NEAR(progress.partial, 1.0 / 3.0, 1e-12);
  EXPECT_EQ(progress.sub_goals[0].description, "sushi inside bowl");
}

TEST_F(SemanticSceneTest, AnyAndNotCombine) {
  const Predicate in_bowl = sushi_in_bowl_;
  const Predicate on_plate = leaf(Predicate::Type::kOn, "sushi", "plate");
  world_.place_object("sushi", world_.site_volume("bowl_region").center);
  settle(world_);
  EXPECT_TRUE(holds(world_, group(Predicate::Type::kAny, {in_bowl, on_plate})));
  EXPECT_FALSE(holds(world_, group(Predicate::Type::kNot, {in_bowl})));
  world_.place_object("sushi", on_table(world_, "sushi"));
  settle(world_);
  EXPECT_FALSE(holds(world_, group(Predicate::Type::kAny, {in_bowl, on_plate})));
  EXPECT_TRUE(holds(world_, group(Predicate::Type::kNot, {in_bowl})));
}

TEST_F(SemanticSceneTest, SuccessNeedsTheGoalToHoldForSeveralSteps) {
  world_.place_object("sushi", world_.site_volume("bowl_region").center);
  settle(world_);
  EXPECT_FALSE(watch(world_, sushi_in_bowl_, kSettledSteps - 1).success);
  EXPECT_TRUE(watch(world_, sushi_in_bowl_, kSettledSteps).success);
}

// --- the expert's own pick and place: held above the target is never success ---

struct PlaceCase {
  std::string scene, task, object;
};
void PrintTo(const PlaceCase& c, std::ostream* os) { *os << c.scene << "/" << c.task; }

class ExpertPlacement : public ::testing::TestWithParam<PlaceCase> {};

TEST_P(ExpertPlacement, HeldAboveTheTargetFailsAndTheEpisodeEndsAfterTheRelease) {
  World world(load_scene(GetParam().scene));
  const Task task = find_task(world.scene(), GetParam().task);
  world.reset(1, task.start);
  ScriptedExpert expert(task.expert);
  TaskMonitor monitor(task, world);
  // carried to the target and lowered, still in the closed gripper
  run_expert_until(world, expert, "pick_place " + GetParam().object + ": release");
  ASSERT_FALSE(expert.finished());
  std::string why;
  EXPECT_FALSE(goal_holds(task.success, world, start_positions(world), &why));
  // held: by the gripper, or above the area's top (the object's middle higher than it may be)
  EXPECT_TRUE(why == GetParam().object + " is held by the gripper" ||
              why.rfind(GetParam().object + " is not in the area", 0) == 0)
      << why;

  // the whole episode, stopped on success: it ends let go of and at rest
  ScriptedExpert again(task.expert);
  EpisodeOptions options;
  options.stop_on_success = true;
  const EpisodeResult result = run_episode(world, task, again, 1, options);
  ASSERT_TRUE(result.progress.success);
  EXPECT_LT(result.steps, task.step_limit);
  EXPECT_GT(world.gripper_opening(), 0.5);
  EXPECT_LT(speed_of(world, GetParam().object), kRestLinearSpeedMps);
  EXPECT_TRUE(goal_holds(task.success, world, start_positions(world), &why)) << why;
}

INSTANTIATE_TEST_SUITE_P(
    PickAndPlace, ExpertPlacement,
    ::testing::Values(PlaceCase{"semantic_generalization", "put_sushi_in_bowl", "sushi"},
                      PlaceCase{"semantic_generalization", "put_corn_on_plate", "corn"},
                      PlaceCase{"drawer", "put_mushroom_in_drawer", "mushroom"},
                      PlaceCase{"dependency", "move_pepper_bottom_right", "bell_pepper"},
                      PlaceCase{"dependency", "put_sushi_in_pot", "sushi"},
                      PlaceCase{"task_generalization", "put_spoon_a_on_towel_a", "spoon_a"}),
    [](const ::testing::TestParamInfo<PlaceCase>& param) { return param.param.task; });

class DrawerSceneTest : public ::testing::Test {
 protected:
  World world_{load_scene("drawer")};
};

TEST_F(DrawerSceneTest, DrawerOpenAndClosedFollowTheSlide) {
  Predicate open = leaf(Predicate::Type::kDrawerOpen, "drawer");
  open.value = 0.8;
  Predicate closed = leaf(Predicate::Type::kDrawerClosed, "drawer");
  closed.value = 0.01;
  world_.set_joint_position("drawer_slide", 0.10);
  EXPECT_TRUE(holds(world_, open));
  EXPECT_FALSE(holds(world_, closed));
  world_.set_joint_position("drawer_slide", 0.04);
  EXPECT_FALSE(holds(world_, open));
  EXPECT_FALSE(holds(world_, closed));
  world_.set_joint_position("drawer_slide", 0.0);
  EXPECT_FALSE(holds(world_, open));
  EXPECT_TRUE(holds(world_, closed));
}

TEST_F(DrawerSceneTest, InsideADrawerMovesWithTheDrawer) {
  world_.set_joint_position("drawer_slide", 0.10);
  const World::SiteVolume region = world_.site_volume("drawer_region");
  world_.place_object("mushroom", region.center - Eigen::Vector3d(region.half_size.x() - 0.03, 0,
                                                                  region.half_size.z()));
  settle(world_);
  std::string why;
  EXPECT_TRUE(holds(world_, leaf(Predicate::Type::kInside, "mushroom", "drawer"), &why)) << why;
  world_.set_joint_position("drawer_slide", 0.0);  // the drawer slides away from the mushroom
  EXPECT_FALSE(holds(world_, leaf(Predicate::Type::kInside, "mushroom", "drawer")));
}

class DependencySceneTest : public ::testing::Test {
 protected:
  DependencySceneTest() { world_.reset(2); }
  // puts an object down at a spot and lets it settle
  void put(const std::string& object, const Eigen::Vector3d& at) {
    world_.place_object(object, at);
    settle(world_, 4);
  }
  Eigen::Vector3d plate_top() const {
    const World::SiteVolume top = world_.site_volume("plate_region");
    return top.center - Eigen::Vector3d(0, 0, top.half_size.z() - 0.001);
  }
  Eigen::Vector3d pot_floor() const {
    const World::SiteVolume inside = world_.site_volume("pot_region");
    return inside.center - Eigen::Vector3d(0, 0, inside.half_size.z() - 0.001);
  }
  World world_{load_scene("dependency")};
  Task task_ = find_task(world_.scene(), "corn_plate_then_sushi_pot");
};

TEST_F(DependencySceneTest, ASequenceSucceedsInOrderAndSettled) {
  TaskMonitor monitor(task_, world_);
  put("corn", plate_top());
  monitor.update(world_);
  put("sushi", pot_floor());
  const TaskProgress p = keep_watching(monitor, world_, kSettledSteps);
  EXPECT_TRUE(p.success);
  EXPECT_DOUBLE_EQ(p.partial, 1.0);
}

TEST_F(DependencySceneTest, UndoingAnEarlierStepUndoesTheSequence) {
  TaskMonitor monitor(task_, world_);
  put("corn", plate_top());
  monitor.update(world_);
  put("sushi", pot_floor());
  monitor.update(world_);
  put("corn", on_table(world_, "corn"));  // taken back off the plate
  const TaskProgress p = keep_watching(monitor, world_, 2 * kSettledSteps);
  EXPECT_FALSE(p.success);
  EXPECT_FALSE(p.sub_goals[0].met);
  EXPECT_EQ(p.sub_goals[0].why_not.rfind("corn is not over plate", 0), 0u) << p.sub_goals[0].why_not;
  EXPECT_DOUBLE_EQ(p.partial, 0.5);
}

TEST_F(DependencySceneTest, ASubGoalPassedOverInTheAirDoesNotCount) {
  TaskMonitor monitor(task_, world_);
  // the corn hangs over the plate for a step, as if carried across it, and is put down elsewhere
  world_.place_object("corn", plate_top() + Eigen::Vector3d(0, 0, 0.02));
  EXPECT_FALSE(monitor.update(world_).sub_goals[0].met);
  put("corn", on_table(world_, "corn"));
  monitor.update(world_);
  put("sushi", pot_floor());
  const TaskProgress p = keep_watching(monitor, world_, 2 * kSettledSteps);
  EXPECT_FALSE(p.success);
  EXPECT_DOUBLE_EQ(p.partial, 0.0);  // the sushi's step does not count before the corn's
  EXPECT_EQ(p.sub_goals[1].why_not, "done out of order");
  EXPECT_TRUE(done_out_of_order(p.sub_goals[1]));
  EXPECT_FALSE(done_out_of_order(p.sub_goals[0])) << "the corn is not on the plate at all";
}

TEST_F(DependencySceneTest, StepsDoneInTheWrongOrderFail) {
  TaskMonitor monitor(task_, world_);
  put("sushi", pot_floor());
  monitor.update(world_);
  put("corn", plate_top());
  const TaskProgress p = keep_watching(monitor, world_, 2 * kSettledSteps);
  EXPECT_FALSE(p.success);
  EXPECT_TRUE(p.sub_goals[0].met);
  EXPECT_FALSE(p.sub_goals[1].met);
  EXPECT_TRUE(done_out_of_order(p.sub_goals[1]));
}

class ClothSceneTest : public ::testing::Test {
 protected:
  World world_{load_scene("task_generalization")};
  Predicate fold_corner(int row, int column) const {
    Predicate p = leaf(Predicate::Type::kFolded, "cloth");
    p.corners = {{row, column}};
    p.fold_to = "center";
    p.value = 0.045;
    return p;
  }
  Task fold_task(int row, int column) const {
    Task task = task_with(world_, fold_corner(row, column));
    ExpertStep fold;
    fold.kind = ExpertStep::Kind::kFoldCorner;
    fold.object = "cloth";
    fold.corner = {row, column};
    task.expert = {fold};
    task.step_limit = 60;
    return task;
  }
};

TEST_F(ClothSceneTest, OnATowelMeansOverItsElementsAsTheyLie) {
  const Predicate p = leaf(Predicate::Type::kOn, "spoon_a", "towel_a");
  world_.place_object("towel_a", {0.25, -0.05, -0.074},
                      Eigen::Quaterniond(Eigen::AngleAxisd(0.4, Eigen::Vector3d::UnitZ())));
  world_.place_object("plate_a", {0.25 + 0.09, -0.05 + 0.09, -0.08});
  world_.place_object("spoon_a", {0.25 + 0.065, -0.05 + 0.065, -0.071});
  for (const auto& other : {"towel_b", "plate_b", "spoon_b", "cloth"}) {
    world_.place_object(other, on_table(world_, other) + Eigen::Vector3d(0, 0, 0.006));
  }
  settle(world_);
  // the spoon lies on the plate beside the turned towel, inside the towel's bounding box
  Eigen::Vector3d lo = Eigen::Vector3d::Constant(1e9), hi = Eigen::Vector3d::Constant(-1e9);
  for (const auto& c : world_.cloth_points("towel_a")) {
    lo = lo.cwiseMin(c);
    hi = hi.cwiseMax(c);
  }
  const Eigen::Vector3d spoon = object_centre(world_, "spoon_a");
  ASSERT_TRUE(spoon.x() > lo.x() && spoon.x() < hi.x() && spoon.y() > lo.y() && spoon.y() < hi.y())
      << "not the state the bounding box passed";
  std::string why;
  EXPECT_FALSE(holds(world_, p, &why));
  EXPECT_EQ(why, "spoon_a is not over towel_a");
  // on the turned towel's middle it is on the towel
  world_.place_object("spoon_a", world_.object_pose("towel_a").position_m + Eigen::Vector3d(0, 0, 0.01));
  settle(world_);
  EXPECT_TRUE(holds(world_, p, &why)) << why;
}

TEST_F(ClothSceneTest, ASpoonUnderATowelLaidOverItIsNotOnTheTowel) {
  const Predicate p = leaf(Predicate::Type::kOn, "spoon_a", "towel_a");
  // the others out of the way along the table's far edge
  world_.place_object("spoon_b", {0.55, -0.32, -0.079});
  world_.place_object("plate_a", {0.55, -0.2, -0.079});
  world_.place_object("plate_b", {0.55, -0.06, -0.079});
  world_.place_object("towel_b", {0.54, 0.1, -0.073});
  world_.place_object("cloth", {0.52, 0.32, -0.071});
  const WorldState towel_flat = world_.save_state();
  const Eigen::Vector3d spot(0.28, -0.02, -0.08);
  world_.place_object("spoon_a", spot);
  // the towel dropped flat onto the spoon from just above its top (1.4 cm high): its middle row
  // comes to lie along the spoon, the rest drapes down to the table
  world_.place_object("towel_a", spot + Eigen::Vector3d(0, 0, 0.014 + 0.006 + 0.003));
  settle(world_);
  const Eigen::Vector3d spoon = object_centre(world_, "spoon_a");
  ASSERT_LT(spoon.z(), -0.07) << "the spoon is not on the table";
  ASSERT_GT(world_.cloth_point("towel_a", 2, 2).z(), spoon.z() + 0.01) << "not covered";
  std::string why;
  EXPECT_FALSE(holds(world_, p, &why));
  EXPECT_EQ(why, "spoon_a is under towel_a");
  EXPECT_TRUE(holds(world_, group(Predicate::Type::kNot, {p}))) << "under is not even over it";
  // the towel flat on the table and the spoon laid on top of it: on the towel
  world_.restore_state(towel_flat);
  world_.place_object("towel_a", spot + Eigen::Vector3d(0, 0, 0.006));
  world_.place_object("spoon_a", spot + Eigen::Vector3d(0, 0, 0.012 + 0.001));
  settle(world_);
  EXPECT_TRUE(holds(world_, p, &why)) << why;
}

TEST_F(ClothSceneTest, ASweptTowelMustLieOnTheTable) {
  Predicate p = leaf(Predicate::Type::kDisplaced, "towel_a");
  p.direction = {0.0, -1.0};
  p.value = 0.06;
  world_.reset(0, find_task(world_.scene(), "sweep_towel_a_right").start);
  const StartPositions start = start_positions(world_);
  const Eigen::Vector3d from = world_.object_pose("towel_a").position_m;
  // carried 8 cm to the right through the air
  world_.place_object("towel_a", from + Eigen::Vector3d(0, -0.08, 0.08));
  std::string why;
  EXPECT_FALSE(goal_holds(p, world_, start, &why));
  EXPECT_NE(why.find("towel_a does not lie on the table"), std::string::npos) << why;
  // put down there, it is swept
  world_.place_object("towel_a", from + Eigen::Vector3d(0, -0.08, 0.0));
  settle(world_);
  EXPECT_TRUE(goal_holds(p, world_, start, &why)) << why;
}

TEST_F(ClothSceneTest, TheExpertsFoldPassesAndAFlapStillHeldUpDoesNot) {
  const Task task = fold_task(0, 0);
  world_.reset(4);
  std::string why;
  EXPECT_FALSE(holds(world_, task.success, &why));
  EXPECT_EQ(why, "cloth corner (0,0) is not folded");

  ScriptedExpert expert(task.expert);
  run_expert_until(world_, expert, "fold cloth: fold over");
  for (int i = 0; i < 3; ++i) world_.step(expert.act(world_));  // the flap up in the air
  ASSERT_EQ(expert.phase(), "fold cloth: fold over");
  EXPECT_FALSE(holds(world_, task.success, &why));
  EXPECT_NE(why.find("cloth does not lie flat on the table"), std::string::npos) << why;

  EpisodeOptions options;
  options.stop_on_success = true;
  ScriptedExpert again(task.expert);
  const EpisodeResult result = run_episode(world_, task, again, 4, options);
  EXPECT_TRUE(result.progress.success) << result.progress.sub_goals[0].why_not;
}

TEST_F(ClothSceneTest, AFlatClothSlidSoACornerLiesWhereTheMiddleWasIsNotFolded) {
  world_.reset(4);
  const Eigen::Vector3d middle = world_.object_pose("cloth").position_m;
  const Eigen::Vector3d corner = world_.cloth_point("cloth", 0, 0);
  world_.place_object("cloth", middle + (middle - corner).cwiseProduct(Eigen::Vector3d(1, 1, 0)));
  settle(world_);
  // the old rule (the corner within 4.5 cm of where the middle started) would pass it
  ASSERT_LT((world_.cloth_point("cloth", 0, 0) - middle).head<2>().norm(), 0.045);
  std::string why;
  EXPECT_FALSE(holds(world_, fold_corner(0, 0), &why));
  EXPECT_EQ(why, "cloth corner (0,0) is not folded");
}

TEST_F(ClothSceneTest, ACrumpledClothIsNotFolded) {
  world_.reset(4);
  const Eigen::Vector3d middle = world_.cloth_point("cloth", 2, 2);
  // an accordion heap: the grid squeezed to a third of its span, zig-zagging up and down
  std::vector<Eigen::Vector3d> heap;
  for (int r = 0; r < 5; ++r) {
    for (int c = 0; c < 5; ++c) {
      heap.push_back(middle + Eigen::Vector3d(0.011 * (r - 2), 0.011 * (c - 2),
                                              0.004 + 0.022 * ((r + c) % 2)));
    }
  }
  heap[0] = middle + Eigen::Vector3d(0.0, 0.0, 0.045);  // the corner on top of the middle
  world_.place_cloth_points("cloth", heap);
  std::string why;
  EXPECT_FALSE(holds(world_, fold_corner(0, 0), &why));
  EXPECT_FALSE(why.empty());
  EXPECT_THROW(world_.place_cloth_points("cloth", {middle}), InputError);
  EXPECT_THROW(world_.place_cloth_points("towel_a", heap), InputError);
}

TEST_F(ClothSceneTest, AClothNudgedAndThenFoldedIsFolded) {
  const Task task = fold_task(4, 4);
  world_.reset(4);
  const Eigen::Vector3d start_middle = world_.object_pose("cloth").position_m;
  world_.place_object("cloth", start_middle + Eigen::Vector3d(-0.04, -0.05, 0.0));
  settle(world_);
  TaskMonitor monitor(task, world_);
  ScriptedExpert expert(task.expert);
  TaskProgress progress;
  for (int i = 0; i < task.step_limit && !expert.finished(); ++i) {
    const Action a = expert.act(world_);
    if (expert.finished()) break;
    world_.step(a);
    progress = monitor.update(world_);
  }
  EXPECT_TRUE(progress.success) << progress.sub_goals[0].why_not << " " << expert.phase();
  // the old rule measured to where the middle started, 6.4 cm away
  EXPECT_GT((world_.cloth_point("cloth", 4, 4) - start_middle).head<2>().norm(), 0.045);
}

// --- task files: good ones load, bad ones are rejected with a message naming the problem ---

class TaskFileTest : public ::testing::Test {
 protected:
  std::filesystem::path write(const std::string& text) {
    const auto path = std::filesystem::temp_directory_path() /
                      ("tra_tasks_" + std::to_string(::getpid()) + "_" + std::to_string(n_++) + ".json");
    std::ofstream(path) << text;
    return path;
  }
  std::string error_of(const std::string& text) {
    try {
      load_tasks(scene_, write(text));
    } catch (const InputError& e) {
      return e.what();
    }
    return "";
  }
  static std::string task_json(const std::string& success, const std::string& expert,
                               int paraphrases = 5) {
    std::string p;
    for (int i = 0; i < paraphrases; ++i) {
      if (i > 0) p += ",";
      p += "\"p\"";
    }
    return R"({"scene": "drawer", "tasks": [{"id": "t", "set": "training", "compositional": false,
      "instruction": "do it", "paraphrases": [)" + p + R"(], "step_limit": 60, "success": )" +
           success + R"(, "expert": )" + expert + "}]}";
  }
  Scene scene_ = load_scene("drawer");
  int n_ = 0;
};

TEST_F(TaskFileTest, EveryShippedTaskFileLoads) {
  for (const auto& name : list_scenes()) {
    if (name == "empty") continue;
    const auto tasks = load_tasks(load_scene(name));
    EXPECT_FALSE(tasks.empty()) << name;
    for (const auto& t : tasks) {
      EXPECT_GE(t.paraphrases.size(), 5u) << t.id;
      EXPECT_EQ(t.step_limit, t.compositional ? 200 : 60) << t.id;
    }
  }
}

TEST_F(TaskFileTest, ThePapersThirteenEvaluationTasksAreDefined) {
  const std::map<std::string, std::vector<std::string>> expected = {
      {"drawer", {"open the drawer", "put the mushroom in the drawer", "close the drawer"}},
      {"task_generalization",
       {"move the spoons onto the plates.", "move the spoons on the towels",
        "fold the cloth into center", "sweep the towels to the right of the table"}},
      {"semantic_generalization",
       {"put the food items on the plate", "put the food items in the bowl",
        "put everything in the bowl"}},
      {"dependency",
       {"open the drawer and then take the mushroom out of the drawer",
        "move the bell pepper to the bottom right corner of the table, and then sweep the towel "
        "to the top right corner of the table",
        "put the corn on the plate and then put the sushi in the pot"}}};
  int found = 0;
  for (const auto& [scene, instructions] : expected) {
    const auto tasks = load_tasks(load_scene(scene));
    for (const auto& instruction : instructions) {
      const bool present = std::any_of(tasks.begin(), tasks.end(), [&](const Task& t) {
        return t.instruction == instruction && t.set != "training";
      });
      EXPECT_TRUE(present) << scene << ": " << instruction;
      found += present;
    }
  }
  EXPECT_EQ(found, 13);
}

TEST_F(TaskFileTest, UnknownObjectInAPredicateIsNamed) {
  const std::string e = error_of(task_json(R"({"inside": {"object": "mushrom", "container": "drawer"}})",
                                           R"([{"open_drawer": {"drawer": "drawer"}}])"));
  EXPECT_NE(e.find("unknown object 'mushrom'"), std::string::npos) << e;
  EXPECT_NE(e.find("task 't'"), std::string::npos) << e;
}

TEST_F(TaskFileTest, UnknownPredicateAndPrimitiveAreNamed) {
  std::string e = error_of(task_json(R"({"levitating": {"object": "mushroom"}})",
                                     R"([{"open_drawer": {"drawer": "drawer"}}])"));
  EXPECT_NE(e.find("unknown predicate 'levitating'"), std::string::npos) << e;
  e = error_of(task_json(R"({"drawer_closed": {"drawer": "drawer"}})", R"([{"juggle": {}}])"));
  EXPECT_NE(e.find("unknown expert primitive 'juggle'"), std::string::npos) << e;
}

TEST_F(TaskFileTest, WrongKindOfObjectIsRejected) {
  const std::string e = error_of(task_json(R"({"drawer_open": {"drawer": "mushroom", "fraction": 0.8}})",
                                           R"([{"open_drawer": {"drawer": "drawer"}}])"));
  EXPECT_NE(e.find("'mushroom' is not of a kind"), std::string::npos) << e;
}

TEST_F(TaskFileTest, TooFewParaphrasesAreRejected) {
  const std::string e = error_of(task_json(R"({"drawer_closed": {"drawer": "drawer"}})",
                                           R"([{"close_drawer": {"drawer": "drawer"}}])", 3));
  EXPECT_NE(e.find("at least 5 paraphrases"), std::string::npos) << e;
}

TEST_F(TaskFileTest, MalformedAndMissingFilesAreNamed) {
  const auto path = write("{\"scene\": \"drawer\", \"tasks\": [");
  try {
    load_tasks(scene_, path);
    FAIL();
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find(path.string()), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("malformed JSON"), std::string::npos) << e.what();
  }
  EXPECT_THROW(load_tasks(scene_, "/nonexistent/tasks.json"), InputError);
  const std::string e = error_of(R"({"scene": "drawer"})");
  EXPECT_NE(e.find("missing key 'tasks'"), std::string::npos) << e;
}

TEST_F(TaskFileTest, UnknownTaskIdListsTheKnownOnes) {
  try {
    find_task(scene_, "open_the_fridge");
    FAIL();
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("open_the_fridge"), std::string::npos);
    EXPECT_NE(std::string(e.what()).find("open_drawer"), std::string::npos);
  }
}

}  // namespace
}  // namespace tra::sim
