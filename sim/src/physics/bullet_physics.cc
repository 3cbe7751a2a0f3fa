#include "sim/physics/bullet_physics.h"

#include <algorithm>
#include <array>
#include <deque>
#include <set>
#include <string>
#include <utility>
#include <vector>

#include <btBulletDynamicsCommon.h>
#include <BulletDynamics/Featherstone/btMultiBody.h>
#include <BulletDynamics/Featherstone/btMultiBodyConstraintSolver.h>
#include <BulletDynamics/Featherstone/btMultiBodyDynamicsWorld.h>
#include <BulletDynamics/Featherstone/btMultiBodyJointLimitConstraint.h>
#include <BulletDynamics/Featherstone/btMultiBodyJointMotor.h>
#include <BulletDynamics/Featherstone/btMultiBodyLinkCollider.h>
#include <BulletSoftBody/btDeformableBodySolver.h>
#include <BulletSoftBody/btDeformableMultiBodyConstraintSolver.h>
#include <BulletSoftBody/btDeformableMultiBodyDynamicsWorld.h>
#include <BulletSoftBody/btSoftBodyRigidBodyCollisionConfiguration.h>

#include "bullet_cloth.h"
#include "bullet_convert.h"
#include "sim/base/error.h"

namespace tra::sim {
namespace {

btTransform frame(const mjtNum* position, const mjtNum* orientation) {
  return btTransform(bt_quaternion(orientation), bt_vector(position));
}

// a world pose from MuJoCo's position and 3x3 rotation matrix (row-major)
btTransform frame_of_matrix(const mjtNum* position, const mjtNum* m) {
  const btMatrix3x3 rotation(static_cast<btScalar>(m[0]), static_cast<btScalar>(m[1]), static_cast<btScalar>(m[2]),
                             static_cast<btScalar>(m[3]), static_cast<btScalar>(m[4]), static_cast<btScalar>(m[5]),
                             static_cast<btScalar>(m[6]), static_cast<btScalar>(m[7]), static_cast<btScalar>(m[8]));
  return btTransform(rotation, bt_vector(position));
}

constexpr btScalar kMargin = 0.001f;  // Bullet's default 4 cm would swell a 3 cm sushi

std::string geom_name(const mjModel* m, int g) {
  const char* name = mj_id2name(m, mjOBJ_GEOM, g);
  const char* body = mj_id2name(m, mjOBJ_BODY, m->geom_bodyid[g]);
  return std::string(name ? name : "#" + std::to_string(g)) + " of body '" + (body ? body : "world") + "'";
}

// the Bullet shape of one geom, in the geom's own frame
std::unique_ptr<btCollisionShape> shape_of(const mjModel* m, int g) {
  const mjtNum* s = m->geom_size + 3 * g;
  std::unique_ptr<btCollisionShape> shape;
  switch (m->geom_type[g]) {
    case mjGEOM_BOX: shape = std::make_unique<btBoxShape>(bt_vector(s)); break;
    case mjGEOM_SPHERE: shape = std::make_unique<btSphereShape>(static_cast<btScalar>(s[0])); break;
    case mjGEOM_CAPSULE:
      shape = std::make_unique<btCapsuleShapeZ>(static_cast<btScalar>(s[0]), static_cast<btScalar>(2 * s[1]));
      break;
    case mjGEOM_CYLINDER:
      shape = std::make_unique<btCylinderShapeZ>(btVector3(static_cast<btScalar>(s[0]), static_cast<btScalar>(s[0]),
                                                           static_cast<btScalar>(s[1])));
      break;
    case mjGEOM_ELLIPSOID: {
      const btVector3 centre(0, 0, 0);
      const btScalar unit = 1;
      auto sphere = std::make_unique<btMultiSphereShape>(&centre, &unit, 1);
      sphere->setLocalScaling(bt_vector(s));
      shape = std::move(sphere);
      break;
    }
    case mjGEOM_PLANE:
      shape = std::make_unique<btStaticPlaneShape>(btVector3(0, 0, 1), 0);
      break;
    default:
      throw InputError("Bullet: collision geom " + geom_name(m, g) + " is of a type (" +
                       std::to_string(m->geom_type[g]) + ") the Bullet backend does not build");
  }
  shape->setMargin(kMargin);
  return shape;
}

// MuJoCo gives a contact the larger of its two geoms' frictions; Bullet's default is their product
btScalar larger_friction(const btCollisionObject* a, const btCollisionObject* b) {
  return std::max(a->getFriction(), b->getFriction());
}
btScalar larger_rolling_friction(const btCollisionObject* a, const btCollisionObject* b) {
  return std::max(a->getRollingFriction(), b->getRollingFriction());
}
btScalar larger_spinning_friction(const btCollisionObject* a, const btCollisionObject* b) {
  return std::max(a->getSpinningFriction(), b->getSpinningFriction());
}

bool collides(const mjModel* m, int g) { return m->geom_contype[g] != 0 || m->geom_conaffinity[g] != 0; }

// The scene's <contact><exclude> pairs (the fingers, the drawer in its cabinet) collide in Bullet
// neither: a filter on the broadphase's pairs (btRigidBody's own ignore list is not consulted
// against a multibody link), by the MuJoCo body each collision object carries as its user index.
// Installed before any object is added, since the broadphase pairs them at once.
struct ExcludedPairs final : btOverlapFilterCallback {
  std::set<std::pair<int, int>> bodies;
  bool needBroadphaseCollision(btBroadphaseProxy* a, btBroadphaseProxy* b) const override {
    const bool by_filter = (a->m_collisionFilterGroup & b->m_collisionFilterMask) != 0 &&
                           (b->m_collisionFilterGroup & a->m_collisionFilterMask) != 0;
    if (!by_filter) return false;
    const int body_a = static_cast<const btCollisionObject*>(a->m_clientObject)->getUserIndex();
    const int body_b = static_cast<const btCollisionObject*>(b->m_clientObject)->getUserIndex();
    return bodies.count({body_a, body_b}) == 0;
  }
};

}  // namespace

// A world of rigid bodies and multibodies, and with cloth one that simulates deformables too
struct Engine {
  explicit Engine(bool deformable) {
    if (deformable) {
      configuration = std::make_unique<btSoftBodyRigidBodyCollisionConfiguration>();
    } else {
      configuration = std::make_unique<btDefaultCollisionConfiguration>();
    }
    dispatcher = std::make_unique<btCollisionDispatcher>(configuration.get());
    if (deformable) {
      deformable_solver = std::make_unique<btDeformableBodySolver>();
      auto constraints = std::make_unique<btDeformableMultiBodyConstraintSolver>();
      constraints->setDeformableSolver(deformable_solver.get());
      world = std::make_unique<btDeformableMultiBodyDynamicsWorld>(dispatcher.get(), &broadphase, constraints.get(),
                                                                   configuration.get(), deformable_solver.get());
      solver = std::move(constraints);
    } else {
      solver = std::make_unique<btMultiBodyConstraintSolver>();
      world = std::make_unique<btMultiBodyDynamicsWorld>(dispatcher.get(), &broadphase, solver.get(),
                                                         configuration.get());
    }
  }
  btDeformableMultiBodyDynamicsWorld* deformable() const {
    return deformable_solver ? static_cast<btDeformableMultiBodyDynamicsWorld*>(world.get()) : nullptr;
  }

  std::unique_ptr<btDefaultCollisionConfiguration> configuration;
  std::unique_ptr<btCollisionDispatcher> dispatcher;
  btDbvtBroadphase broadphase;
  std::unique_ptr<btDeformableBodySolver> deformable_solver;
  std::unique_ptr<btMultiBodyConstraintSolver> solver;
  std::unique_ptr<btMultiBodyDynamicsWorld> world;
};

struct BulletPhysics::Impl {
  const mjModel* model;
  std::vector<ClothGrid> cloth_grids;
  ExcludedPairs excluded;  // outlives the broadphase that calls it
  Engine engine{!cloth_grids.empty()};
  btMultiBodyDynamicsWorld& world = *engine.world;
  std::unique_ptr<BulletCloth> cloth;  // goes before the world it is in
  int finger_actuator = -1;            // whose target tells the cloth's pinch to let go

  std::vector<std::unique_ptr<btCollisionShape>> shapes;
  std::vector<std::unique_ptr<btRigidBody>> rigid;
  // per MuJoCo body: its Bullet body (null: nothing that collides), and whether it is on a free joint
  std::vector<btRigidBody*> body_of;
  std::vector<bool> free;
  // a free body's frame seen from its centre of mass (the Bullet body's frame)
  std::vector<btTransform> origin_from_com;
  // a free body's joint position at the last kVelocityWindowSubsteps pushes, oldest first: the
  // velocity written back is its motion over them (a body resting on cloth jitters on Bullet's
  // contacts by up to 0.7 rad/s within a substep while it turns by 2 degrees a second)
  std::vector<std::deque<std::array<mjtNum, 7>>> pushed;

  // Articulations: bodies on one hinge or slide joint each hanging from a fixed body, as
  // btMultiBodies on a fixed base: the arm (the subtree of `base_link`, whose joints have the
  // position servos of their MuJoCo actuators as joint motors) and each drawer (a slide joint
  // from the world). The arm comes first when the scene has one.
  struct Link {
    int body = -1, joint = -1, actuator = -1;
    btMultiBodyJointMotor* servo = nullptr;
    // An actuated slide joint (a finger) is pushed with MuJoCo's own actuator force, kp (target -
    // q), plus its joint damping. A servo squeezing an object never reaches its target, so it
    // would push at its force limit, the same force wherever the finger stands: a held object
    // then drifts sideways between the pads unopposed and tips over (the pepper did). With
    // MuJoCo's law the grip force and the stiffness that centres the object are MuJoCo's.
    bool spring = false;
    btScalar damping = 0;  // of a finger or an unactuated joint; the arm's servos are stiff velocity constraints
  };
  struct Articulation {
    int root = 0;  // the fixed body it hangs from (0: the world)
    std::unique_ptr<btMultiBody> body;
    std::vector<Link> links;
  };
  std::vector<Articulation> articulations;
  const Articulation* arm = nullptr;
  std::vector<std::unique_ptr<btMultiBodyLinkCollider>> colliders;
  std::vector<std::unique_ptr<btMultiBodyConstraint>> constraints;
  std::vector<bool> articulated;
  // per MuJoCo body: the collision object of its geoms (for the scene's contact exclusions)
  std::vector<btCollisionObject*> collision_of;

  explicit Impl(const mjModel* m) : model(m), cloth_grids(find_cloth_grids(m)), body_of(static_cast<std::size_t>(m->nbody), nullptr),
                                     free(static_cast<std::size_t>(m->nbody), false),
                                     origin_from_com(static_cast<std::size_t>(m->nbody), btTransform::getIdentity()),
                                     pushed(static_cast<std::size_t>(m->nbody)),
                                     articulated(static_cast<std::size_t>(m->nbody), false),
                                     collision_of(static_cast<std::size_t>(m->nbody), nullptr) {
    world.setGravity(bt_vector(m->opt.gravity));
    gCalculateCombinedFrictionCallback = larger_friction;  // process-wide; every world here wants it
    gCalculateCombinedRollingFrictionCallback = larger_rolling_friction;
    gCalculateCombinedSpinningFrictionCallback = larger_spinning_friction;
    world.getSolverInfo().m_numIterations = 50;
    world.getSolverInfo().m_splitImpulse = 1;
    exclude_contacts();
    articulations.reserve(static_cast<std::size_t>(m->nbody));  // Link pointers stay valid
    if (const int base = mj_name2id(m, mjOBJ_BODY, "base_link"); base >= 0) {
      std::vector<int> bodies = subtree(base);
      bodies.erase(bodies.begin());
      articulated[static_cast<std::size_t>(base)] = true;
      build_articulation(base, bodies);
      arm = &articulations.back();
    }
    for (int b = 1; b < m->nbody; ++b) {
      if (m->body_parentid[b] != 0 || articulated[static_cast<std::size_t>(b)]) continue;
      const std::vector<int> bodies = subtree(b);
      if (std::all_of(bodies.begin(), bodies.end(), [&](int c) { return on_one_hinge_or_slide(c); })) {
        build_articulation(0, bodies);
      }
    }
    for (const ClothGrid& grid : cloth_grids) {
      for (int b : grid.bodies) articulated[static_cast<std::size_t>(b)] = true;  // not rigid bodies
    }
    for (int b = 0; b < m->nbody; ++b) {
      if (!articulated[static_cast<std::size_t>(b)]) build_body(b);
    }
    if (!cloth_grids.empty()) {
      cloth = std::make_unique<BulletCloth>(m, cloth_grids, *engine.deformable());
      const int hand = mj_name2id(m, mjOBJ_BODY, "gripper_link");
      const int left = mj_name2id(m, mjOBJ_BODY, "left_finger_link");
      const int right = mj_name2id(m, mjOBJ_BODY, "right_finger_link");
      finger_actuator = mj_name2id(m, mjOBJ_ACTUATOR, "left_finger");
      if (hand >= 0 && left >= 0 && right >= 0 && arm && finger_actuator >= 0) {
        cloth->set_gripper(static_cast<btMultiBodyLinkCollider*>(collision_of[static_cast<std::size_t>(hand)]),
                           collision_of[static_cast<std::size_t>(left)],
                           collision_of[static_cast<std::size_t>(right)]);
      }
    }
  }

  ~Impl() {
    for (auto& c : constraints) world.removeMultiBodyConstraint(c.get());
    for (auto& c : colliders) world.removeCollisionObject(c.get());
    for (auto& a : articulations) world.removeMultiBody(a.body.get());
    for (auto& body : rigid) world.removeRigidBody(body.get());
  }

  // a body's Bullet link frame in its own coordinates: its centre of mass on its principal axes
  // (the fixed base keeps its body frame)
  btTransform link_frame(int b, int root) const {
    return b == root ? btTransform::getIdentity() : frame(model->body_ipos + 3 * b, model->body_iquat + 4 * b);
  }

  // the collision geoms of a body as one compound, with their mean sliding friction
  struct Collision {
    std::unique_ptr<btCompoundShape> shape;
    btScalar friction = 0;
  };

  // body b's collision geoms in the frame `f` (body coordinates)
  Collision compound_of(int b, const btTransform& f) {
    Collision c{std::make_unique<btCompoundShape>(), 0};
    for (int g = 0; g < model->ngeom; ++g) {
      if (model->geom_bodyid[g] != b || !collides(model, g)) continue;
      auto shape = shape_of(model, g);
      c.shape->addChildShape(f.inverse() * frame(model->geom_pos + 3 * g, model->geom_quat + 4 * g), shape.get());
      shapes.push_back(std::move(shape));
      c.friction += static_cast<btScalar>(model->geom_friction[3 * g]);
    }
    if (c.shape->getNumChildShapes() > 0) c.friction /= static_cast<btScalar>(c.shape->getNumChildShapes());
    return c;
  }

  bool on_one_hinge_or_slide(int b) const {
    const int j = model->body_jntadr[b];
    return model->body_jntnum[b] == 1 && (model->jnt_type[j] == mjJNT_HINGE || model->jnt_type[j] == mjJNT_SLIDE);
  }

  // b and its descendants, parents before children (MuJoCo numbers bodies depth first)
  std::vector<int> subtree(int b) const {
    std::vector<int> out{b};
    std::vector<bool> in(static_cast<std::size_t>(model->nbody), false);
    in[static_cast<std::size_t>(b)] = true;
    for (int c = b + 1; c < model->nbody; ++c) {
      if (!in[static_cast<std::size_t>(model->body_parentid[c])]) continue;
      in[static_cast<std::size_t>(c)] = true;
      out.push_back(c);
    }
    return out;
  }

  void add_collider(Articulation& a, int link, Collision collision, int body) {
    if (collision.shape->getNumChildShapes() == 0) return;
    auto collider = std::make_unique<btMultiBodyLinkCollider>(a.body.get(), link);
    collider->setCollisionShape(collision.shape.get());
    collider->setFriction(collision.friction);
    collider->setUserIndex(body);
    world.addCollisionObject(collider.get(), btBroadphaseProxy::DefaultFilter, btBroadphaseProxy::AllFilter);
    if (link < 0) {
      a.body->setBaseCollider(collider.get());
    } else {
      a.body->getLink(link).m_collider = collider.get();
    }
    collision_of[static_cast<std::size_t>(body)] = collider.get();
    shapes.push_back(std::move(collision.shape));
    colliders.push_back(std::move(collider));
  }

  // `bodies` (parents before children, each on one hinge or slide joint, each parent the root or
  // one of them) as a btMultiBody on a fixed base at `root`; the root's own geoms are its base
  // collider unless it is the world (whose geoms are static bodies of their own)
  void build_articulation(int root, const std::vector<int>& bodies) {
    const mjModel* m = model;
    Articulation& a = articulations.emplace_back();
    a.root = root;
    std::vector<int> index_of(static_cast<std::size_t>(m->nbody), -1);
    for (const int b : bodies) {
      if (!on_one_hinge_or_slide(b)) {
        const char* name = mj_id2name(m, mjOBJ_BODY, b);
        throw InputError(std::string("Bullet: articulated body '") + (name ? name : "?") +
                         "' must have exactly one hinge or slide joint");
      }
      articulated[static_cast<std::size_t>(b)] = true;
      index_of[static_cast<std::size_t>(b)] = static_cast<int>(a.links.size());
      Link link;
      link.body = b;
      link.joint = m->body_jntadr[b];
      for (int u = 0; u < m->nu; ++u) {
        if (m->actuator_trntype[u] == mjTRN_JOINT && m->actuator_trnid[2 * u] == link.joint) link.actuator = u;
      }
      if (link.actuator < 0) link.damping = static_cast<btScalar>(m->dof_damping[m->jnt_dofadr[link.joint]]);
      a.links.push_back(link);
    }
    a.body = std::make_unique<btMultiBody>(static_cast<int>(a.links.size()), 0, btVector3(0, 0, 0), true, false);
    a.body->setBaseWorldTransform(root == 0 ? btTransform::getIdentity()
                                            : frame(m->body_pos + 3 * root, m->body_quat + 4 * root));
    a.body->setHasSelfCollision(false);
    for (std::size_t i = 0; i < a.links.size(); ++i) {
      const int b = a.links[i].body, j = a.links[i].joint, p = m->body_parentid[b];
      const btTransform parent_frame = link_frame(p, root), own_frame = link_frame(b, root);
      const btTransform in_parent = frame(m->body_pos + 3 * b, m->body_quat + 4 * b);
      const btTransform this_in_parent_frame = parent_frame.inverse() * in_parent * own_frame;
      const btVector3 pivot = bt_vector(m->jnt_pos + 3 * j);  // body coordinates
      const btVector3 axis = own_frame.getBasis().transpose() * bt_vector(m->jnt_axis + 3 * j);
      const btVector3 parent_com_to_pivot = parent_frame.inverse() * (in_parent * pivot);
      const btVector3 pivot_to_com = own_frame.getBasis().transpose() * (own_frame.getOrigin() - pivot);
      // MuJoCo's armature is rotor inertia (or mass) along the joint
      const btScalar armature = static_cast<btScalar>(m->dof_armature[m->jnt_dofadr[j]]);
      const int parent = p == root ? -1 : index_of[static_cast<std::size_t>(p)];
      auto mass = static_cast<btScalar>(m->body_mass[b]);
      btVector3 inertia = bt_vector(m->body_inertia + 3 * b);
      const btQuaternion parent_to_this = this_in_parent_frame.getRotation().inverse();
      if (m->jnt_type[j] == mjJNT_HINGE) {
        inertia += armature * axis * axis;
        a.body->setupRevolute(static_cast<int>(i), mass, inertia, parent, parent_to_this, axis, parent_com_to_pivot,
                              pivot_to_com, true);
      } else {
        mass += armature;
        a.body->setupPrismatic(static_cast<int>(i), mass, inertia, parent, parent_to_this, axis, parent_com_to_pivot,
                               pivot_to_com, true);
      }
    }
    a.body->finalizeMultiDof();
    world.addMultiBody(a.body.get());
    if (root != 0) add_collider(a, -1, compound_of(root, link_frame(root, root)), root);
    const auto dt = static_cast<btScalar>(m->opt.timestep);
    for (std::size_t i = 0; i < a.links.size(); ++i) {
      Link& link = a.links[i];
      const int index = static_cast<int>(i);
      add_collider(a, index, compound_of(link.body, link_frame(link.body, root)), link.body);
      if (m->jnt_limited[link.joint]) {
        constraints.push_back(std::make_unique<btMultiBodyJointLimitConstraint>(
            a.body.get(), index, static_cast<btScalar>(m->jnt_range[2 * link.joint]),
            static_cast<btScalar>(m->jnt_range[2 * link.joint + 1])));
        world.addMultiBodyConstraint(constraints.back().get());
      }
      if (link.actuator >= 0 && m->jnt_type[link.joint] == mjJNT_SLIDE) {
        // a finger: MuJoCo's actuator force law rather than a stiff servo (see Link::spring)
        link.spring = true;
        link.damping = static_cast<btScalar>(m->dof_damping[m->jnt_dofadr[link.joint]]);
      } else if (link.actuator >= 0) {
        const auto force = static_cast<btScalar>(m->actuator_forcerange[2 * link.actuator + 1]);
        auto motor = std::make_unique<btMultiBodyJointMotor>(a.body.get(), index, 0, 0, force * dt);
        link.servo = motor.get();
        world.addMultiBodyConstraint(motor.get());
        constraints.push_back(std::move(motor));
      } else if (const mjtNum loss = m->dof_frictionloss[m->jnt_dofadr[link.joint]]; loss > 0) {
        // dry friction: a motor holding the joint still with at most the friction loss
        auto friction_motor = std::make_unique<btMultiBodyJointMotor>(a.body.get(), index, 0,
                                                                      static_cast<btScalar>(loss) * dt);
        world.addMultiBodyConstraint(friction_motor.get());
        constraints.push_back(std::move(friction_motor));
      }
    }
  }

  void exclude_contacts() {
    for (int e = 0; e < model->nexclude; ++e) {
      const int signature = model->exclude_signature[e];
      const int a = (signature >> 16) - 1, b = (signature & 0xFFFF) - 1;  // MuJoCo stores body ids + 1
      excluded.bodies.insert({a, b});
      excluded.bodies.insert({b, a});
    }
    world.getPairCache()->setOverlapFilterCallback(&excluded);
  }

  void pull_articulations(const mjData* d) {
    for (Articulation& a : articulations) {
      for (std::size_t i = 0; i < a.links.size(); ++i) {
        const int j = a.links[i].joint;
        a.body->setJointPos(static_cast<int>(i), static_cast<btScalar>(d->qpos[model->jnt_qposadr[j]]));
        a.body->setJointVel(static_cast<int>(i), static_cast<btScalar>(d->qvel[model->jnt_dofadr[j]]));
      }
      btAlignedObjectArray<btQuaternion> rotations;
      btAlignedObjectArray<btVector3> origins;
      a.body->forwardKinematics(rotations, origins);
      a.body->updateCollisionObjectWorldTransforms(rotations, origins);
    }
  }

  // each servo towards its actuator's control (a stiff, force-limited velocity constraint); the
  // unactuated joints' viscous damping as a joint force
  void drive_articulations(const mjData* d) {
    for (Articulation& a : articulations) {
      for (std::size_t i = 0; i < a.links.size(); ++i) {
        Link& link = a.links[i];
        const int index = static_cast<int>(i);
        if (link.spring) {
          const btScalar q = a.body->getJointPos(index), qdot = a.body->getJointVel(index);
          a.body->addJointTorque(index, actuator_force(link.actuator, q, qdot, d) - link.damping * qdot);
        } else if (link.servo) {
          link.servo->setPositionTarget(static_cast<btScalar>(d->ctrl[link.actuator]), kServoPositionGain);
          link.servo->setVelocityTarget(0, kServoVelocityGain);
        } else if (link.damping > 0) {
          a.body->addJointTorque(index, -link.damping * a.body->getJointVel(index));
        }
      }
    }
  }

  // the force MuJoCo's actuator u (gain fixed, bias affine, as a position actuator's) applies at
  // joint position q and velocity qdot: gain ctrl + b0 + b1 q + b2 qdot, within its ranges
  btScalar actuator_force(int u, btScalar q, btScalar qdot, const mjData* d) const {
    const mjModel* m = model;
    mjtNum ctrl = d->ctrl[u];
    if (m->actuator_ctrllimited[u]) ctrl = std::clamp(ctrl, m->actuator_ctrlrange[2 * u], m->actuator_ctrlrange[2 * u + 1]);
    const mjtNum* bias = m->actuator_biasprm + mjNBIAS * u;
    mjtNum force = m->actuator_gainprm[mjNGAIN * u] * ctrl + bias[0] + bias[1] * q + bias[2] * qdot;
    if (m->actuator_forcelimited[u]) {
      force = std::clamp(force, m->actuator_forcerange[2 * u], m->actuator_forcerange[2 * u + 1]);
    }
    return static_cast<btScalar>(force);
  }

  static constexpr btScalar kServoPositionGain = 0.1f, kServoVelocityGain = 1.0f;

  void build_body(int b) {
    const mjModel* m = model;
    std::vector<int> geoms;
    for (int g = 0; g < m->ngeom; ++g) {
      if (m->geom_bodyid[g] == b && collides(m, g)) geoms.push_back(g);
    }
    if (geoms.empty()) return;
    const bool is_free = m->body_jntnum[b] == 1 && m->jnt_type[m->body_jntadr[b]] == mjJNT_FREE;
    free[static_cast<std::size_t>(b)] = is_free;
    // a free body's Bullet frame is its centre of mass on its principal axes
    const btTransform com = is_free ? frame(m->body_ipos + 3 * b, m->body_iquat + 4 * b) : btTransform::getIdentity();
    origin_from_com[static_cast<std::size_t>(b)] = com.inverse();
    auto compound = std::make_unique<btCompoundShape>();
    btScalar friction = 0, rolling = 0, spinning = 0;
    for (int g : geoms) {
      if (m->geom_type[g] == mjGEOM_PLANE) {  // an infinite plane stands alone, static
        add_static_plane(g);
        continue;
      }
      auto shape = shape_of(m, g);
      compound->addChildShape(com.inverse() * frame(m->geom_pos + 3 * g, m->geom_quat + 4 * g), shape.get());
      shapes.push_back(std::move(shape));
      friction += static_cast<btScalar>(m->geom_friction[3 * g]);
      spinning += static_cast<btScalar>(m->geom_friction[3 * g + 1]);
      rolling += static_cast<btScalar>(m->geom_friction[3 * g + 2]);
    }
    if (compound->getNumChildShapes() == 0) return;
    const auto n = static_cast<btScalar>(compound->getNumChildShapes());
    const btScalar mass = is_free ? static_cast<btScalar>(m->body_mass[b]) : 0;
    btRigidBody::btRigidBodyConstructionInfo info(mass, nullptr, compound.get(),
                                                  is_free ? bt_vector(m->body_inertia + 3 * b) : btVector3(0, 0, 0));
    info.m_friction = friction / n;
    info.m_rollingFriction = rolling / n;
    info.m_spinningFriction = spinning / n;
    auto body = std::make_unique<btRigidBody>(info);
    if (!is_free) {
      body->setCollisionFlags(body->getCollisionFlags() | btCollisionObject::CF_KINEMATIC_OBJECT);
    }
    body->setActivationState(DISABLE_DEACTIVATION);  // MuJoCo never puts a body to sleep either
    body->setUserIndex(b);
    world.addRigidBody(body.get());
    body_of[static_cast<std::size_t>(b)] = body.get();
    collision_of[static_cast<std::size_t>(b)] = body.get();
    shapes.push_back(std::move(compound));
    rigid.push_back(std::move(body));
  }

  void add_static_plane(int g) {
    auto shape = shape_of(model, g);
    btRigidBody::btRigidBodyConstructionInfo info(0, nullptr, shape.get());
    info.m_friction = static_cast<btScalar>(model->geom_friction[3 * g]);
    auto body = std::make_unique<btRigidBody>(info);
    body->setWorldTransform(frame(model->geom_pos + 3 * g, model->geom_quat + 4 * g));
    body->setUserIndex(model->geom_bodyid[g]);
    world.addRigidBody(body.get());
    shapes.push_back(std::move(shape));
    rigid.push_back(std::move(body));
  }

  void follow_kinematic(const mjData* d) {
    for (int b = 0; b < model->nbody; ++b) {
      btRigidBody* body = body_of[static_cast<std::size_t>(b)];
      if (!body || free[static_cast<std::size_t>(b)]) continue;
      body->setWorldTransform(frame_of_matrix(d->xpos + 3 * b, d->xmat + 9 * b));
    }
  }
};

BulletPhysics::BulletPhysics(const mjModel* model) : impl_(std::make_unique<Impl>(model)) {}
BulletPhysics::~BulletPhysics() = default;

void BulletPhysics::pull(const mjData* d) {
  const mjModel* m = impl_->model;
  impl_->follow_kinematic(d);
  impl_->pull_articulations(d);
  for (int b = 0; b < m->nbody; ++b) {
    btRigidBody* body = impl_->body_of[static_cast<std::size_t>(b)];
    if (!body || !impl_->free[static_cast<std::size_t>(b)]) continue;
    body->setWorldTransform(frame_of_matrix(d->xipos + 3 * b, d->ximat + 9 * b));
    mjtNum velocity[6];  // angular, then linear at the centre of mass, world frame
    mj_objectVelocity(m, d, mjOBJ_BODY, b, velocity, 0);
    body->setAngularVelocity(bt_vector(velocity));
    body->setLinearVelocity(bt_vector(velocity + 3));
    body->clearForces();
    impl_->pushed[static_cast<std::size_t>(b)].clear();
  }
  if (impl_->cloth) impl_->cloth->pull(m, d);
}

void BulletPhysics::step(const mjData* d) {
  impl_->follow_kinematic(d);
  impl_->drive_articulations(d);
  if (impl_->cloth && impl_->finger_actuator >= 0) impl_->cloth->update_pinch(d->ctrl[impl_->finger_actuator]);
  const auto dt = static_cast<btScalar>(impl_->model->opt.timestep);
  impl_->world.stepSimulation(dt, 1, dt);
}

void BulletPhysics::push(mjData* d) const {
  const mjModel* m = impl_->model;
  for (int b = 0; b < m->nbody; ++b) {
    const btRigidBody* body = impl_->body_of[static_cast<std::size_t>(b)];
    if (!body || !impl_->free[static_cast<std::size_t>(b)]) continue;
    const btTransform com = body->getWorldTransform();
    const btTransform origin = com * impl_->origin_from_com[static_cast<std::size_t>(b)];
    const int j = m->body_jntadr[b];
    mjtNum* qpos = d->qpos + m->jnt_qposadr[j];
    mjtNum* qvel = d->qvel + m->jnt_dofadr[j];
    const btVector3 p = origin.getOrigin();
    const btQuaternion q = origin.getRotation();
    qpos[0] = p.x(), qpos[1] = p.y(), qpos[2] = p.z();
    qpos[3] = q.w(), qpos[4] = q.x(), qpos[5] = q.y(), qpos[6] = q.z();
    auto& recent = impl_->pushed[static_cast<std::size_t>(b)];
    if (recent.empty()) {
      // a free joint moves with the velocity of the body's origin (world frame) and turns with
      // the angular velocity in the body's own frame
      const btVector3 w = body->getAngularVelocity();
      const btVector3 v = body->getLinearVelocity() + w.cross(p - com.getOrigin());
      const btVector3 w_local = origin.getBasis().transpose() * w;
      qvel[0] = v.x(), qvel[1] = v.y(), qvel[2] = v.z();
      qvel[3] = w_local.x(), qvel[4] = w_local.y(), qvel[5] = w_local.z();
    } else {
      const mjtNum span = static_cast<mjtNum>(recent.size()) * m->opt.timestep;
      const std::array<mjtNum, 7>& then = recent.front();
      for (int i = 0; i < 3; ++i) qvel[i] = (qpos[i] - then[static_cast<std::size_t>(i)]) / span;
      mju_subQuat(qvel + 3, qpos + 3, then.data() + 3);  // in the body's frame, as a free joint's
      mju_scl3(qvel + 3, qvel + 3, 1 / span);
    }
    std::array<mjtNum, 7> now;
    std::copy(qpos, qpos + 7, now.begin());
    recent.push_back(now);
    if (recent.size() > kVelocityWindowSubsteps) recent.pop_front();
  }
  for (const Impl::Articulation& a : impl_->articulations) {
    for (std::size_t i = 0; i < a.links.size(); ++i) {
      const int j = a.links[i].joint;
      d->qpos[m->jnt_qposadr[j]] = a.body->getJointPos(static_cast<int>(i));
      d->qvel[m->jnt_dofadr[j]] = a.body->getJointVel(static_cast<int>(i));
    }
  }
  if (impl_->cloth) impl_->cloth->push(m, d);
  mj_kinematics(m, d);
  mj_comPos(m, d);
}

int BulletPhysics::arm_links() const { return impl_->arm ? static_cast<int>(impl_->arm->links.size()) : 0; }

int BulletPhysics::cloth_nodes() const { return impl_->cloth ? impl_->cloth->nodes() : 0; }

int BulletPhysics::pinched_nodes() const { return impl_->cloth ? impl_->cloth->pinched() : 0; }

int BulletPhysics::articulations() const { return static_cast<int>(impl_->articulations.size()); }

std::array<double, 3> BulletPhysics::link_position(int link) const {
  const btVector3 p = impl_->arm->body->localPosToWorld(link, btVector3(0, 0, 0));
  return {p.x(), p.y(), p.z()};
}

int BulletPhysics::contacts(int body_a, int body_b) const {
  const btCollisionObject* a = impl_->collision_of.at(static_cast<std::size_t>(body_a));
  const btCollisionObject* b = impl_->collision_of.at(static_cast<std::size_t>(body_b));
  int n = 0;
  btDispatcher* dispatcher = impl_->world.getDispatcher();
  for (int i = 0; i < dispatcher->getNumManifolds(); ++i) {
    const btPersistentManifold* manifold = dispatcher->getManifoldByIndexInternal(i);
    const bool between = (manifold->getBody0() == a && manifold->getBody1() == b) ||
                         (manifold->getBody0() == b && manifold->getBody1() == a);
    if (!between) continue;
    for (int c = 0; c < manifold->getNumContacts(); ++c) n += manifold->getContactPoint(c).getDistance() <= 0 ? 1 : 0;
  }
  return n;
}

int BulletPhysics::dynamic_bodies() const {
  int n = 0;
  for (std::size_t b = 0; b < impl_->body_of.size(); ++b) n += impl_->body_of[b] && impl_->free[b] ? 1 : 0;
  return n;
}

int BulletPhysics::kinematic_bodies() const {
  int n = 0;
  for (std::size_t b = 0; b < impl_->body_of.size(); ++b) n += impl_->body_of[b] && !impl_->free[b] ? 1 : 0;
  return n;
}

}  // namespace tra::sim
