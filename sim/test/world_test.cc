#include "sim/physics/world.h"

#include <cmath>

#include <gtest/gtest.h>

#include "sim/base/error.h"

namespace tra::sim {
namespace {

constexpr double kPi = 3.14159265358979323846;

World empty_world() { return World(load_scene("empty")); }

// steers the end effector to an absolute pose with in-range deltas, like a scripted expert
void drive_to(World& world, const Eigen::Vector3d& position, double yaw, int steps) {
  for (int i = 0; i < steps; ++i) {
    const Eigen::Vector3d delta = (position - world.ee_target_position()).cwiseMax(-0.05).cwiseMin(0.05);
    const double current_yaw = rpy_from_rotation(world.ee_rotation()).z();
    const Eigen::Vector3d rpy = rpy_from_rotation(world.ee_rotation());
    Action a{delta.x(), delta.y(), delta.z(),
             std::clamp(-rpy.x(), -0.25, 0.25), std::clamp(-rpy.y(), -0.25, 0.25),
             std::clamp(yaw - current_yaw, -0.25, 0.25), 1.0};
    world.step(a);
  }
}

TEST(WorldTest, JointRangesMatchTheRealArm) {
  World world = empty_world();
  const mjModel* m = world.model();
  const std::map<std::string, std::pair<double, double>> expected = {
      {"waist", {-3.14158, 3.14158}},        {"shoulder", {-1.88496, 1.98968}},
      {"elbow", {-2.14675, 1.6057}},         {"forearm_roll", {-3.14158, 3.14158}},
      {"wrist_angle", {-1.74533, 2.14675}},  {"wrist_rotate", {-3.14158, 3.14158}},
      {"left_finger", {0.015, 0.037}},       {"right_finger", {0.015, 0.037}}};
  for (const auto& [name, range] : expected) {
    const int j = mj_name2id(m, mjOBJ_JOINT, name.c_str());
    ASSERT_GE(j, 0) << name;
    EXPECT_TRUE(m->jnt_limited[j]) << name;
    EXPECT_NEAR(m->jnt_range[2 * j], range.first, 1e-9) << name;
    EXPECT_NEAR(m->jnt_range[2 * j + 1], range.second, 1e-9) << name;
  }
}

TEST(WorldTest, ResetPutsTheArmAtHomeWithTheGripperOpen) {
  World world = empty_world();
  world.reset(3);
  EXPECT_EQ(world.step_index(), 0);
  EXPECT_GT(world.gripper_opening(), 0.95);
  const mjData* d = world.data();
  for (int i = 0; i < 6; ++i) EXPECT_NEAR(d->qpos[i], kArmHome[i], 0.01) << "joint " << i;
}

TEST(WorldTest, ArmReachesTargetsAcrossTheWorkspace) {
  World world = empty_world();
  int checked = 0;
  for (double x : {0.18, 0.28, 0.40}) {
    for (double y : {-0.12, 0.0, 0.12, 0.22}) {
      for (double z : {-0.05, 0.05, 0.15}) {
        for (double yaw : {-0.6, 0.0, 0.8}) {
          world.reset(0);
          const Eigen::Vector3d target(x, y, z);
          drive_to(world, target, yaw, 20);
          const Eigen::Vector3d rpy = rpy_from_rotation(world.ee_rotation());
          EXPECT_LT((world.ee_position() - target).norm(), 0.01)
              << "target " << target.transpose() << " yaw " << yaw << " reached "
              << world.ee_position().transpose();
          const Eigen::Matrix3d wanted = rotation_from_rpy(0, 0, yaw);
          const double angle = Eigen::AngleAxisd(wanted * world.ee_rotation().transpose()).angle();
          EXPECT_LT(angle, 3.0 * kPi / 180.0)
              << "target " << target.transpose() << " yaw " << yaw << " rpy " << rpy.transpose();
          ++checked;
        }
      }
    }
  }
  EXPECT_EQ(checked, 108);
}

TEST(WorldTest, SameSeedAndActionsGiveIdenticalStates) {
  World a = empty_world();
  World b = empty_world();
  a.reset(11);
  b.reset(11);
  for (int i = 0; i < 15; ++i) {
    const Action action{0.02 * std::sin(i), 0.03 * std::cos(i), -0.01, 0.0, 0.0, 0.05,
                        i % 2 == 0 ? 1.0 : 0.0};
    a.step(action);
    b.step(action);
    ASSERT_EQ(a.save_state(), b.save_state()) << "step " << i;
  }
}

TEST(WorldTest, RestoredStateReplaysBitForBit) {
  World world = empty_world();
  world.reset(5);
  const Action action{0.03, -0.02, 0.01, 0.0, 0.05, 0.0, 0.0};
  world.step(action);
  const WorldState saved = world.save_state();
  world.step(action);
  world.step(action);
  const WorldState expected = world.save_state();
  world.restore_state(saved);
  EXPECT_EQ(world.save_state(), saved);
  world.step(action);
  world.step(action);
  EXPECT_EQ(world.save_state(), expected);
}

TEST(WorldTest, NanActionIsRejectedNamingTheComponent) {
  World world = empty_world();
  Action action{0, 0, 0, 0, 0, 0, 1};
  action[2] = std::nan("");
  try {
    world.step(action);
    FAIL() << "expected InputError";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("action[2] (dz)"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("scene 'empty'"), std::string::npos) << e.what();
  }
  EXPECT_EQ(world.step_index(), 0);
}

TEST(WorldTest, OutOfRangeActionsAreRejected) {
  World world = empty_world();
  Action too_far{0.2, 0, 0, 0, 0, 0, 1};
  EXPECT_THROW(world.step(too_far), InputError);
  Action bad_gripper{0, 0, 0, 0, 0, 0, 1.5};
  try {
    world.step(bad_gripper);
    FAIL();
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("gripper"), std::string::npos) << e.what();
  }
  world.step(Action{0, 0, 0, 0, 0, 0, 1});  // the world still works
  EXPECT_EQ(world.step_index(), 1);
}

TEST(WorldTest, ExplodingSimulationEndsWithAnErrorNamingSceneAndStep) {
  World world = empty_world();
  world.step(Action{0, 0, 0, 0, 0, 0, 1});
  // corrupt the physics the way a diverging solver does
  WorldState state = world.save_state();
  state.values[7 + 2] = std::nan("");  // qpos[2]
  world.restore_state(state);
  try {
    world.step(Action{0, 0, 0, 0, 0, 0, 1});
    FAIL() << "expected SimulationError";
  } catch (const SimulationError& e) {
    const std::string message = e.what();
    EXPECT_NE(message.find("scene 'empty'"), std::string::npos) << message;
    EXPECT_NE(message.find("step 1"), std::string::npos) << message;
  }
  EXPECT_THROW(world.step(Action{0, 0, 0, 0, 0, 0, 1}), SimulationError);
  world.reset(1);
  world.step(Action{0, 0, 0, 0, 0, 0, 1});
  EXPECT_EQ(world.step_index(), 1);
}

TEST(WorldTest, GripperClosesAndOpens) {
  World world = empty_world();
  for (int i = 0; i < 3; ++i) world.step(Action{0, 0, 0, 0, 0, 0, 0.0});
  EXPECT_LT(world.gripper_opening(), 0.05);
  for (int i = 0; i < 3; ++i) world.step(Action{0, 0, 0, 0, 0, 0, 1.0});
  EXPECT_GT(world.gripper_opening(), 0.95);
}

TEST(SceneTest, MissingSceneIsAnErrorNamingIt) {
  try {
    load_scene("no_such_scene");
    FAIL();
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("no_such_scene"), std::string::npos) << e.what();
  }
}

}  // namespace
}  // namespace tra::sim
