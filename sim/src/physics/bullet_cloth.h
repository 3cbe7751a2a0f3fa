#pragma once

// Cloth for the Bullet backend (sim/bullet_physics.h): each MuJoCo cloth composite as a Bullet
// deformable (a mass-spring btSoftBody), its state written back into the composite's joints.
//
// MuJoCo 2.2's composites name their elements PREFIXB<i>_<j>. Two kinds are read: a grid of
// particles (each element on x, y, z slide joints from the world, held at its spacing by
// tendons) and a hinged cloth (a tree of elements on two hinges each, under a free joint). Either
// way the soft body has a node per element, springs to its grid neighbours only (as the
// composite joins neighbours only, so a fold stays folded), and a node at each cell's centre,
// held by springs to the cell's corners, with four triangles around it to collide with (so that
// a cell folds along either of its diagonals).
//
// Bullet does not hold a cloth by friction between two gripper pads as MuJoCo does (a closing pad
// slides over a node rather than squeezing it), so a pinch is a constraint: a node that a closing
// pad reaches is anchored to the hand until the fingers are told to open.

#include <cstddef>
#include <memory>
#include <string>
#include <vector>

#include <mujoco/mujoco.h>

class btDeformableMultiBodyDynamicsWorld;
class btMultiBodyLinkCollider;
class btCollisionObject;

namespace tra::sim {

/// The velocities Bullet writes back into MuJoCo, a body's and a cloth node's, are its motion
/// over this many substeps: at rest on contacts, Bullet's own jitter within a substep.
inline constexpr std::size_t kVelocityWindowSubsteps = 10;

/// One cloth composite of a model: its elements on a rows x cols grid.
struct ClothGrid {
  std::string prefix;
  int rows = 0, cols = 0;
  std::vector<int> bodies;  ///< MuJoCo body of element (i, j) at i * cols + j
  bool hinged = false;      ///< a hinge tree under a free joint; otherwise slide-joint particles
  int first_dof = 0, dofs = 0;  ///< the composite's degrees of freedom, contiguous in qvel
};

/// The cloth composites of `model`, in the order of their first element. Throws InputError
/// naming a composite whose elements do not fill its grid or are neither kind.
std::vector<ClothGrid> find_cloth_grids(const mjModel* model);

/// The soft bodies of a model's cloths in one Bullet world.
class BulletCloth final {
 public:
  /// A soft body per grid, at rest in the shape the model has at qpos0, added to `world`.
  BulletCloth(const mjModel* model, std::vector<ClothGrid> grids,
              btDeformableMultiBodyDynamicsWorld& world);
  ~BulletCloth();
  BulletCloth(const BulletCloth&) = delete;
  BulletCloth& operator=(const BulletCloth&) = delete;

  /// The grippers that pinch: the hand that holds what is pinched and its two pads.
  void set_gripper(btMultiBodyLinkCollider* hand, const btCollisionObject* left_pad,
                   const btCollisionObject* right_pad);

  /// Node positions and velocities from the elements' poses in `data` (kinematics current).
  void pull(const mjModel* model, const mjData* data);
  /// Before a step: anchors to the hand each node that a closing pad's inner face reaches (where
  /// MuJoCo's pads would squeeze it), and lets everything go once the fingers are told to open
  /// (`finger_target`, a finger's position target, m) by more than a few millimetres.
  void update_pinch(double finger_target);
  /// Writes each composite's joints (qpos, qvel) so its elements sit at the nodes: the slide
  /// joints directly, a hinged tree by damped least squares from where it was. Leaves `data`'s
  /// kinematics current. The velocities are the nodes' motion since the last push.
  void push(const mjModel* model, mjData* data);

  /// Nodes of all soft bodies: an element's and a cell centre's.
  int nodes() const;
  /// Nodes held by a pinch now.
  int pinched() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace tra::sim
