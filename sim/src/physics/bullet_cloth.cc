#include "bullet_cloth.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <deque>
#include <limits>
#include <map>
#include <numeric>
#include <regex>
#include <tuple>

#include <Eigen/Cholesky>
#include <Eigen/Core>
#include <btBulletDynamicsCommon.h>
#include <BulletDynamics/Featherstone/btMultiBodyLinkCollider.h>
#include <BulletSoftBody/btDeformableGravityForce.h>
#include <BulletSoftBody/btDeformableMassSpringForce.h>
#include <BulletSoftBody/btDeformableMultiBodyDynamicsWorld.h>
#include <BulletSoftBody/btSoftBody.h>

#include "bullet_convert.h"
#include "sim/base/error.h"

namespace tra::sim {
namespace {

bool joints_are(const mjModel* m, int b, int count, mjtJoint type) {
  if (m->body_jntnum[b] != count) return false;
  for (int j = m->body_jntadr[b]; j < m->body_jntadr[b] + count; ++j) {
    if (m->jnt_type[j] != type) return false;
  }
  return true;
}

// The mass-spring cloth: springs between grid neighbours only, as MuJoCo's composites join
// neighbours only (tendons, hinges), so a fold does not spring back; stiff enough that a 16 cm
// cloth lifted by a corner stretches by a few millimetres, where MuJoCo's does not at all
constexpr btScalar kStretchStiffness = 200, kStretchDamping = 0.05f;
// a cell's centre node weighs this share of an element (light: MuJoCo has no mass there)
constexpr btScalar kCentreMassShare = 0.2f;
// a pad touches a node within its radius and Bullet's margins
constexpr btScalar kPinchReach = 0.0025f;
// closing: the pads came this much closer in a step; told to open by kReleaseM, they let go
constexpr btScalar kClosingM = 1e-5f;
constexpr double kReleaseM = 0.003;

// A gripper pad: the first box of its link's compound, in the world
struct Pad {
  btTransform frame;
  const btBoxShape* box = nullptr;

  // Whether the pad, closing towards `other`, catches the node at `x` (of radius `radius`): the
  // node lies against its inner face (the side facing `other`), within the face's extent. MuJoCo's
  // pads squeeze the element there; in Bullet the pad would slide over the node instead.
  bool catches(const btVector3& x, btScalar radius, const Pad& other) const {
    const btVector3 half = box->getHalfExtentsWithoutMargin();
    const btVector3 local = frame.invXform(x);
    const btVector3 towards = frame.invXform(other.frame.getOrigin());
    const int thin = half.minAxis();
    const int a = (thin + 1) % 3, b = (thin + 2) % 3;
    if (std::abs(local[a]) > half[a] || std::abs(local[b]) > half[b]) return false;
    if (local[thin] * towards[thin] <= 0) return false;  // behind the pad, not between the two
    const btScalar gap = std::abs(local[thin]) - half[thin] - radius;
    return gap <= kPinchReach;
  }
};

// the mean of value(k) over the four element nodes k around a cell's centre
template <typename Value>
btVector3 ring_mean(const std::array<int, 4>& ring, Value value) {
  btVector3 sum(0, 0, 0);
  for (int k : ring) sum += value(k);
  return sum * btScalar(0.25);
}

Pad pad_of(const btCollisionObject* link) {
  Pad pad;
  const btCollisionShape* shape = link->getCollisionShape();
  if (!shape->isCompound()) return pad;
  const auto* compound = static_cast<const btCompoundShape*>(shape);
  for (int k = 0; k < compound->getNumChildShapes(); ++k) {
    if (compound->getChildShape(k)->getShapeType() != BOX_SHAPE_PROXYTYPE) continue;
    pad.box = static_cast<const btBoxShape*>(compound->getChildShape(k));
    pad.frame = link->getWorldTransform() * compound->getChildTransform(k);
    break;
  }
  return pad;
}

}  // namespace

std::vector<ClothGrid> find_cloth_grids(const mjModel* m) {
  static const std::regex element("(.+)B([0-9]+)_([0-9]+)");
  std::map<std::string, std::vector<std::tuple<int, int, int>>> found;  // prefix: (i, j, body)
  std::vector<std::string> order;
  for (int b = 1; b < m->nbody; ++b) {
    const char* name = mj_id2name(m, mjOBJ_BODY, b);
    std::cmatch match;
    if (!name || !std::regex_match(name, match, element)) continue;
    if (found.count(match[1].str()) == 0) order.push_back(match[1].str());
    found[match[1].str()].emplace_back(std::stoi(match[2].str()), std::stoi(match[3].str()), b);
  }
  std::vector<ClothGrid> grids;
  for (const auto& prefix : order) {
    const auto& elements = found[prefix];
    ClothGrid grid;
    grid.prefix = prefix;
    for (const auto& [i, j, b] : elements) {
      grid.rows = std::max(grid.rows, i + 1);
      grid.cols = std::max(grid.cols, j + 1);
    }
    grid.bodies.assign(static_cast<std::size_t>(grid.rows * grid.cols), -1);
    for (const auto& [i, j, b] : elements) grid.bodies[static_cast<std::size_t>(i * grid.cols + j)] = b;
    if (std::count(grid.bodies.begin(), grid.bodies.end(), -1) > 0 || grid.rows < 2 || grid.cols < 2) {
      throw InputError("Bullet: cloth '" + prefix + "': its elements " + prefix + "B<i>_<j> do not fill a grid of at least 2 x 2");
    }
    auto in_grid = [&](int b) { return std::find(grid.bodies.begin(), grid.bodies.end(), b) != grid.bodies.end(); };
    const bool particles = std::all_of(grid.bodies.begin(), grid.bodies.end(), [&](int b) {
      return m->body_parentid[b] == 0 && joints_are(m, b, 3, mjJNT_SLIDE);
    });
    int roots = 0;
    bool tree = true;
    for (int b : grid.bodies) {
      if (!in_grid(m->body_parentid[b])) {
        ++roots;
        tree = tree && joints_are(m, b, 1, mjJNT_FREE);
      } else {
        tree = tree && m->body_jntnum[b] >= 1 && joints_are(m, b, m->body_jntnum[b], mjJNT_HINGE);
      }
    }
    grid.hinged = !particles && tree && roots == 1;
    if (!particles && !grid.hinged) {
      throw InputError("Bullet: cloth '" + prefix + "': its elements are neither particles on three slide joints "
                       "nor a tree of hinges under one free joint");
    }
    int lo = m->nv, hi = 0;
    for (int b : grid.bodies) {
      lo = std::min(lo, m->body_dofadr[b]);
      hi = std::max(hi, m->body_dofadr[b] + m->body_dofnum[b]);
      grid.dofs += m->body_dofnum[b];
    }
    if (hi - lo != grid.dofs) {
      throw InputError("Bullet: cloth '" + prefix + "': its degrees of freedom are not contiguous");
    }
    grid.first_dof = lo;
    grids.push_back(std::move(grid));
  }
  return grids;
}

struct BulletCloth::Impl {
  struct Soft {
    ClothGrid grid;
    btSoftBody* body = nullptr;
    std::unique_ptr<btDeformableMassSpringForce> springs;
    std::unique_ptr<btDeformableGravityForce> gravity;
    btScalar radius = 0;                   // of an element's geom: how thick the cloth is
    std::vector<std::array<int, 4>> centres;  // the element nodes around each centre node
    std::vector<btVector3> rest;           // element positions at qpos0 (particles: where qpos is 0)
    std::vector<bool> pinched;
    // node positions at the last kVelocityWindowSubsteps pushes, oldest first: a node resting on the
    // table hops by a step of gravity and back, so the velocity written back is its mean over
    // that window
    std::deque<std::vector<btVector3>> pushed;
  };
  btDeformableMultiBodyDynamicsWorld& world;
  std::vector<Soft> soft;
  btMultiBodyLinkCollider* hand = nullptr;
  const btCollisionObject* left_pad = nullptr;
  const btCollisionObject* right_pad = nullptr;
  btScalar pads_apart = 0;              // their centres' distance at the last update
  double tightest_while_holding = 0;    // the fingers' target opening, since the pinch began

  explicit Impl(btDeformableMultiBodyDynamicsWorld& w) : world(w) {}
  ~Impl() {
    for (Soft& s : soft) {
      world.removeForce(s.body, s.springs.get());
      world.removeForce(s.body, s.gravity.get());
      world.removeSoftBody(s.body);
      delete s.body;
    }
  }
};

BulletCloth::BulletCloth(const mjModel* m, std::vector<ClothGrid> grids,
                         btDeformableMultiBodyDynamicsWorld& world)
    : impl_(std::make_unique<Impl>(world)) {
  btSoftBodyWorldInfo& info = world.getWorldInfo();
  info.m_gravity = bt_vector(m->opt.gravity);
  info.m_sparsesdf.Initialize();
  mjData* rest = mj_makeData(m);
  mj_kinematics(m, rest);
  for (ClothGrid& grid : grids) {
    Impl::Soft s;
    const int n = grid.rows * grid.cols;
    std::vector<btVector3> x(static_cast<std::size_t>(n));
    std::vector<btScalar> mass(static_cast<std::size_t>(n));
    btScalar friction = 0;
    for (int k = 0; k < n; ++k) {
      const int b = grid.bodies[static_cast<std::size_t>(k)];
      x[static_cast<std::size_t>(k)] = bt_vector(rest->xpos + 3 * b);
      mass[static_cast<std::size_t>(k)] = static_cast<btScalar>(m->body_mass[b]);
      const int g = m->body_geomadr[b];
      if (g >= 0) {
        s.radius = std::max(s.radius, static_cast<btScalar>(m->geom_size[3 * g]));
        friction = std::max(friction, static_cast<btScalar>(m->geom_friction[3 * g]));
      }
    }
    s.rest = x;
    // a node at each cell's centre, after the elements' nodes: a cell of two triangles folds only
    // along the diagonal they share, and folded along the other one its triangles collapse (and
    // Bullet's contacts with them turn to NaN); four triangles around a centre fold along either
    auto node = [&](int i, int j) { return i * grid.cols + j; };
    const btScalar element_mass = std::accumulate(mass.begin(), mass.end(), btScalar{0}) / static_cast<btScalar>(n);
    for (int i = 0; i + 1 < grid.rows; ++i) {
      for (int j = 0; j + 1 < grid.cols; ++j) {
        const std::array<int, 4> ring = {node(i, j), node(i + 1, j), node(i + 1, j + 1), node(i, j + 1)};
        s.centres.push_back(ring);
        x.push_back(ring_mean(ring, [&](int k) { return x[static_cast<std::size_t>(k)]; }));
        mass.push_back(kCentreMassShare * element_mass);
      }
    }
    // the cloth keeps MuJoCo's mass
    const btScalar total = std::accumulate(mass.begin(), mass.end(), btScalar{0});
    for (btScalar& m_k : mass) m_k *= element_mass * static_cast<btScalar>(n) / total;
    s.body = new btSoftBody(&info, static_cast<int>(x.size()), x.data(), mass.data());
    auto link = [&](int a, int b) { s.body->appendLink(a, b); };
    std::size_t cell = 0;
    for (int i = 0; i < grid.rows; ++i) {
      for (int j = 0; j < grid.cols; ++j) {
        if (i + 1 < grid.rows) link(node(i, j), node(i + 1, j));
        if (j + 1 < grid.cols) link(node(i, j), node(i, j + 1));
        if (i + 1 < grid.rows && j + 1 < grid.cols) {
          const int centre = n + static_cast<int>(cell);
          const std::array<int, 4>& ring = s.centres[cell++];
          for (std::size_t k = 0; k < ring.size(); ++k) {
            link(centre, ring[k]);
            s.body->appendFace(centre, ring[k], ring[(k + 1) % ring.size()]);
          }
        }
      }
    }
    s.body->getCollisionShape()->setMargin(s.radius);
    s.body->m_cfg.kDF = friction;
    s.body->m_cfg.kCHR = 1;
    s.body->m_cfg.kKHR = 1;
    s.body->m_cfg.collisions = btSoftBody::fCollision::SDF_RD | btSoftBody::fCollision::SDF_RDF;
    s.body->setCollisionFlags(0);
    s.body->setActivationState(DISABLE_DEACTIVATION);
    s.body->setUserIndex(-1);
    world.addSoftBody(s.body);
    s.springs = std::make_unique<btDeformableMassSpringForce>(kStretchStiffness, kStretchDamping, true);
    world.addForce(s.body, s.springs.get());
    s.gravity = std::make_unique<btDeformableGravityForce>(info.m_gravity);
    world.addForce(s.body, s.gravity.get());
    s.pinched.assign(x.size(), false);
    s.grid = std::move(grid);
    impl_->soft.push_back(std::move(s));
  }
  mj_deleteData(rest);
}

BulletCloth::~BulletCloth() = default;

void BulletCloth::set_gripper(btMultiBodyLinkCollider* hand, const btCollisionObject* left_pad,
                              const btCollisionObject* right_pad) {
  impl_->hand = hand;
  impl_->left_pad = left_pad;
  impl_->right_pad = right_pad;
}

void BulletCloth::pull(const mjModel* m, const mjData* d) {
  for (Impl::Soft& s : impl_->soft) {
    for (std::size_t k = 0; k < s.grid.bodies.size(); ++k) {
      const int b = s.grid.bodies[k];
      mjtNum velocity[6];  // angular, then linear, world frame
      mj_objectVelocity(m, d, mjOBJ_BODY, b, velocity, 0);
      btSoftBody::Node& n = s.body->m_nodes[static_cast<int>(k)];
      n.m_x = n.m_q = bt_vector(d->xpos + 3 * b);
      n.m_v = n.m_vn = bt_vector(velocity + 3);
      n.m_f = btVector3(0, 0, 0);
    }
    for (std::size_t c = 0; c < s.centres.size(); ++c) {
      btSoftBody::Node& centre = s.body->m_nodes[static_cast<int>(s.grid.bodies.size() + c)];
      centre.m_x = centre.m_q = ring_mean(s.centres[c], [&](int k) { return s.body->m_nodes[k].m_x; });
      centre.m_v = centre.m_vn = ring_mean(s.centres[c], [&](int k) { return s.body->m_nodes[k].m_v; });
      centre.m_f = btVector3(0, 0, 0);
    }
    for (std::size_t k = 0; k < s.pinched.size(); ++k) {
      if (s.pinched[k]) s.body->removeAnchor(static_cast<int>(k));
      s.pinched[k] = false;
    }
    s.pushed.clear();
    s.body->updateBounds();
  }
}

void BulletCloth::update_pinch(double finger_target) {
  if (!impl_->hand || !impl_->left_pad || !impl_->right_pad) return;
  const Pad left = pad_of(impl_->left_pad), right = pad_of(impl_->right_pad);
  if (!left.box || !right.box) return;
  const btScalar apart = (left.frame.getOrigin() - right.frame.getOrigin()).length();
  const bool closing = impl_->pads_apart > 0 && apart < impl_->pads_apart - kClosingM;
  impl_->pads_apart = apart;
  bool holding = false;
  for (Impl::Soft& s : impl_->soft) {
    for (int k = 0; k < s.body->m_nodes.size(); ++k) {
      const btVector3& x = s.body->m_nodes[k].m_x;
      const bool pinched = s.pinched[static_cast<std::size_t>(k)];
      if (!pinched && closing && (left.catches(x, s.radius, right) || right.catches(x, s.radius, left))) {
        s.body->appendDeformableAnchor(k, impl_->hand);
        s.pinched[static_cast<std::size_t>(k)] = true;
        impl_->tightest_while_holding = finger_target;
      }
      holding = holding || s.pinched[static_cast<std::size_t>(k)];
    }
  }
  if (!holding) return;
  impl_->tightest_while_holding = std::min(impl_->tightest_while_holding, finger_target);
  if (finger_target <= impl_->tightest_while_holding + kReleaseM) return;
  for (Impl::Soft& s : impl_->soft) {  // the pads open: everything they held goes
    for (int k = 0; k < s.body->m_nodes.size(); ++k) {
      if (!s.pinched[static_cast<std::size_t>(k)]) continue;
      s.body->removeAnchor(k);
      s.pinched[static_cast<std::size_t>(k)] = false;
    }
  }
}

void BulletCloth::push(const mjModel* m, mjData* d) {
  for (Impl::Soft& s : impl_->soft) {
    const ClothGrid& grid = s.grid;
    const int n = static_cast<int>(grid.bodies.size());
    std::vector<btVector3> now(static_cast<std::size_t>(n)), velocity(static_cast<std::size_t>(n));
    for (int k = 0; k < n; ++k) now[static_cast<std::size_t>(k)] = s.body->m_nodes[k].m_x;
    const auto span = static_cast<btScalar>(static_cast<double>(s.pushed.size()) * m->opt.timestep);
    for (std::size_t k = 0; k < now.size(); ++k) {
      velocity[k] = s.pushed.empty() ? s.body->m_nodes[static_cast<int>(k)].m_v : (now[k] - s.pushed.front()[k]) / span;
    }
    s.pushed.push_back(std::move(now));
    if (s.pushed.size() > kVelocityWindowSubsteps) s.pushed.pop_front();
    if (!grid.hinged) {
      for (int k = 0; k < n; ++k) {
        const int b = grid.bodies[static_cast<std::size_t>(k)];
        const btSoftBody::Node& node = s.body->m_nodes[k];
        const btVector3 offset = node.m_x - s.rest[static_cast<std::size_t>(k)];
        mjtNum rotation[9];
        mju_quat2Mat(rotation, m->body_quat + 4 * b);
        for (int j = m->body_jntadr[b]; j < m->body_jntadr[b] + 3; ++j) {
          mjtNum axis[3];
          mju_rotVecMat(axis, m->jnt_axis + 3 * j, rotation);
          const btVector3 a = bt_vector(axis);
          d->qpos[m->jnt_qposadr[j]] = offset.dot(a);
          d->qvel[m->jnt_dofadr[j]] = velocity[static_cast<std::size_t>(k)].dot(a);
        }
      }
      continue;
    }
    // a hinged tree: its free joint and hinges such that its elements sit at the nodes, by
    // Gauss-Newton steps from where they are (one or two, as the cloth moves little in a step)
    const int dofs = grid.dofs;
    std::vector<mjtNum> jacobian(static_cast<std::size_t>(3 * m->nv));
    Eigen::MatrixXd normal(dofs, dofs);
    Eigen::VectorXd gradient(dofs), gradient_v(dofs);
    std::vector<mjtNum> step(static_cast<std::size_t>(m->nv), 0.0);
    constexpr double kDamping = 1e-7, kTolerance = 1e-4;
    constexpr int kIterations = 4;
    for (int iteration = 0; iteration <= kIterations; ++iteration) {
      mj_kinematics(m, d);
      mj_comPos(m, d);
      normal.setZero();
      gradient.setZero();
      gradient_v.setZero();
      double worst = 0;
      for (int k = 0; k < n; ++k) {
        const int b = grid.bodies[static_cast<std::size_t>(k)];
        const btSoftBody::Node& node = s.body->m_nodes[k];
        Eigen::Vector3d residual(node.m_x.x() - d->xpos[3 * b], node.m_x.y() - d->xpos[3 * b + 1],
                                 node.m_x.z() - d->xpos[3 * b + 2]);
        worst = std::max(worst, residual.norm());
        mj_jacBody(m, d, jacobian.data(), nullptr, b);
        Eigen::Map<const Eigen::Matrix<double, 3, Eigen::Dynamic, Eigen::RowMajor>> full(jacobian.data(), 3, m->nv);
        const auto j = full.middleCols(grid.first_dof, dofs);
        normal.noalias() += j.transpose() * j;
        gradient.noalias() += j.transpose() * residual;
        const btVector3& v = velocity[static_cast<std::size_t>(k)];
        gradient_v.noalias() += j.transpose() * Eigen::Vector3d(v.x(), v.y(), v.z());
      }
      normal.diagonal().array() += kDamping;
      const Eigen::LDLT<Eigen::MatrixXd> solve(normal);
      if (worst < kTolerance || iteration == kIterations) {
        const Eigen::VectorXd qvel = solve.solve(gradient_v);
        for (int i = 0; i < dofs; ++i) d->qvel[grid.first_dof + i] = qvel[i];
        break;
      }
      const Eigen::VectorXd delta = solve.solve(gradient);
      for (int i = 0; i < dofs; ++i) step[static_cast<std::size_t>(grid.first_dof + i)] = delta[i];
      mj_integratePos(m, d->qpos, step.data(), 1.0);
    }
  }
}

int BulletCloth::nodes() const {
  int n = 0;
  for (const auto& s : impl_->soft) n += s.body->m_nodes.size();
  return n;
}

int BulletCloth::pinched() const {
  int n = 0;
  for (const auto& s : impl_->soft) n += static_cast<int>(std::count(s.pinched.begin(), s.pinched.end(), true));
  return n;
}

}  // namespace tra::sim
