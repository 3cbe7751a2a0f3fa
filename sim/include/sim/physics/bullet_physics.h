#pragma once

// Bullet 3.24 as a second physics engine for a scene MuJoCo has loaded: the bodies and collision
// geoms come from the compiled mjModel, and the state goes back and forth through mjData, so
// everything that reads mjData (rendering, predicates, recording) is unchanged.
//
// Every body on a free joint (objects, containers) is a Bullet rigid body with a compound of its
// collision geoms. Bodies on one hinge or slide joint each, hanging from a fixed body, are
// btMultiBodies on a fixed base: the arm (the subtree of `base_link`), whose joints are driven
// towards their position actuators' controls (mjData::ctrl) by force-limited joint motors (the
// fingers by MuJoCo's own actuator force, kp (ctrl - q) within its range, so a grasp squeezes as
// hard and holds as centred as MuJoCo's), and each drawer (a prismatic link from the world, with its joint's range, damping and friction
// loss). Every other body (the table, walls, a cabinet) is a kinematic body that follows mjData.
// The scene's contact exclusions hold in Bullet too. Each cloth composite (a grid of particles,
// or hinged towel) is a deformable mass-spring soft body whose elements' joints follow its nodes
// (sim/src/bullet_cloth.h); a pinch of the gripper holds a node as a constraint. The velocities
// written back are each body's and node's motion over the last few substeps, not Bullet's
// contact jitter within one.

#include <array>
#include <memory>

#include <mujoco/mujoco.h>

namespace tra::sim {

class BulletPhysics final {
 public:
  /// Builds the Bullet world of `model` (gravity and time step from its options). Box, sphere,
  /// capsule, cylinder and ellipsoid geoms become Bullet shapes; geoms that collide with nothing
  /// (contype and conaffinity 0) are left out. Throws InputError naming a collision geom of a
  /// type Bullet is not given here (mesh, height field).
  explicit BulletPhysics(const mjModel* model);
  ~BulletPhysics();
  BulletPhysics(const BulletPhysics&) = delete;
  BulletPhysics& operator=(const BulletPhysics&) = delete;

  /// Takes every body's pose and every free body's velocity from `data` (whose kinematics must
  /// be current: after mj_forward or mj_kinematics).
  void pull(const mjData* data);
  /// Moves the kinematic bodies to `data`'s current poses, sets the arm's servo targets from its
  /// position actuators' `ctrl`, and advances Bullet by one model time step.
  void step(const mjData* data);
  /// Writes the free bodies', the articulations' and the cloths' joint positions and velocities
  /// into `data`'s qpos and qvel and recomputes its kinematics; the other joints are left as they
  /// are.
  void push(mjData* data) const;

  /// Bodies simulated by Bullet (on free joints) and bodies that follow mjData.
  int dynamic_bodies() const;
  int kinematic_bodies() const;
  /// Contact points (touching or penetrating) between two MuJoCo bodies' geoms after the last
  /// step; 0 for a body without collision geoms.
  int contacts(int body_a, int body_b) const;
  /// Nodes of the cloth soft bodies (one per composite element and one per cell), and how many a
  /// pinch holds.
  int cloth_nodes() const;
  int pinched_nodes() const;
  /// Fixed-base btMultiBodies: the arm and each drawer.
  int articulations() const;
  /// The arm's links (one per joint) and where the centre of mass of one is now, world frame.
  int arm_links() const;
  std::array<double, 3> link_position(int link) const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace tra::sim
