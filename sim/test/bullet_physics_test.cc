// The rigid part of the Bullet backend against MuJoCo on the same scene: objects that MuJoCo
// has brought to rest stay at rest under Bullet, and an object dropped from above lands where
// MuJoCo had it resting (the shapes, frames, masses and contacts carried over correctly).

#include "sim/bullet_physics.h"

#include <gtest/gtest.h>

#include <map>
#include <string>

#include "sim/error.h"
#include "sim/scene.h"
#include "sim/world.h"

namespace tra::sim {
namespace {

// Bullet time steps of the model's own length (2 ms), mjData following each
void run_bullet(BulletPhysics& bullet, World& world, double seconds) {
  mjData* d = const_cast<mjData*>(world.data());
  const int steps = static_cast<int>(seconds / world.model()->opt.timestep);
  for (int i = 0; i < steps; ++i) {
    bullet.step(d);
    bullet.push(d);
  }
}

std::map<std::string, Eigen::Vector3d> rigid_positions(const World& world) {
  std::map<std::string, Eigen::Vector3d> out;
  for (const SceneObject& o : world.scene().objects) {
    if (o.kind == ObjectKind::kRigid || o.kind == ObjectKind::kContainer) out[o.name] = world.object_pose(o.name).position_m;
  }
  return out;
}

TEST(BulletPhysicsTest, EveryFreeBodyIsSimulatedAndTheRestFollowsMuJoCo) {
  World world(load_scene("semantic_generalization"));
  BulletPhysics bullet(world.model());
  EXPECT_EQ(bullet.dynamic_bodies(), 6) << "bowl, plate, banana, corn, sushi, mushroom";
  EXPECT_GT(bullet.kinematic_bodies(), 6) << "the table and the arm's links at least";
}

TEST(BulletPhysicsTest, ObjectsMuJoCoBroughtToRestStayAtRest) {
  for (std::uint64_t seed : {1, 2, 3}) {
    World world(load_scene("semantic_generalization"));
    world.reset(seed);
    const auto before = rigid_positions(world);
    BulletPhysics bullet(world.model());
    bullet.pull(world.data());
    run_bullet(bullet, world, 1.0);
    for (const auto& [name, p] : rigid_positions(world)) {
      EXPECT_LT((p - before.at(name)).norm(), 0.005) << name << ", seed " << seed << ": moved from "
                                                     << before.at(name).transpose() << " to " << p.transpose();
    }
  }
}

TEST(BulletPhysicsTest, ADroppedObjectLandsWhereMuJoCoHadItResting) {
  World world(load_scene("semantic_generalization"));
  world.reset(4);
  const auto rest = rigid_positions(world);
  for (const std::string name : {"corn", "sushi", "mushroom", "banana"}) {
    const ObjectPose pose = world.object_pose(name);
    world.place_object(name, pose.position_m + Eigen::Vector3d(0, 0, 0.03), pose.orientation);
  }
  BulletPhysics bullet(world.model());
  bullet.pull(world.data());
  run_bullet(bullet, world, 1.5);
  for (const std::string name : {"corn", "sushi", "mushroom", "banana"}) {
    const Eigen::Vector3d landed = world.object_pose(name).position_m;
    const Eigen::Vector3d was = rest.at(name);
    EXPECT_LT((landed - was).head<2>().norm(), 0.01) << name << ": landed at " << landed.transpose() << ", rested at "
                                                     << was.transpose();
    EXPECT_NEAR(landed.z(), was.z(), 0.003) << name;
  }
}

}  // namespace
}  // namespace tra::sim
