// The success predicates over simulator state (see Predicate and goal_holds in sim/task.h).

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <map>
#include <string>
#include <utility>

#include "sim/base/error.h"
#include "sim/tasks/task.h"

namespace tra::sim {
namespace {

using Vector2 = Eigen::Vector2d;
using Vector3 = Eigen::Vector3d;

// a contact point of a surface counts as on its top face this far below it (m)
constexpr double kTopFaceSlackM = 0.003;
// an object's centre may be this far below a surface's top face (it sinks in a little)
constexpr double kCentreBelowTopM = 0.005;
// a heap in a container may stand this far above its rim (m)
constexpr double kHeapAboveRimM = 0.02;
// without settling (under `not`), "on" reaches this far above the support (m)
constexpr double kOnReachAboveM = 0.06;
// an object over a cloth may stick out past its outer elements' centres by this much (m)
constexpr double kClothFootprintPadM = 0.01;
// a cloth holds an object up through a contact whose normal, from the cloth into the object, is
// within 60 degrees of straight up: the cloth beneath it, not laid over it
constexpr double kClothSupportMinNormalZ = 0.5;
// a folded cloth covers at most its fold's share of the flat area plus this, at least the
// blintz fold's (four corners in) less this; smaller is a heap, not a fold
constexpr double kFootprintSlack = 0.1;
constexpr double kFoldedMinFootprint = 0.4;

double cross(const Vector2& o, const Vector2& a, const Vector2& b) {
  return (a - o).x() * (b - o).y() - (a - o).y() * (b - o).x();
}

// area of the convex hull of points in the plane (Andrew's monotone chain)
double convex_hull_area(std::vector<Vector2> points) {
  if (points.size() < 3) return 0.0;
  std::sort(points.begin(), points.end(), [](const Vector2& a, const Vector2& b) {
    return a.x() < b.x() || (a.x() == b.x() && a.y() < b.y());
  });
  std::vector<Vector2> hull(2 * points.size());
  std::size_t k = 0;
  for (std::size_t i = 0; i < points.size(); ++i) {
    while (k >= 2 && cross(hull[k - 2], hull[k - 1], points[i]) <= 0) --k;
    hull[k++] = points[i];
  }
  for (std::size_t i = points.size() - 1, lower = k + 1; i > 0; --i) {
    while (k >= lower && cross(hull[k - 2], hull[k - 1], points[i - 1]) <= 0) --k;
    hull[k++] = points[i - 1];
  }
  double twice_area = 0.0;
  for (std::size_t i = 0; i + 1 < k; ++i) {
    twice_area += hull[i].x() * hull[i + 1].y() - hull[i + 1].x() * hull[i].y();
  }
  return 0.5 * std::abs(twice_area);
}

double distance_to_segment(const Vector2& p, const Vector2& a, const Vector2& b) {
  const Vector2 ab = b - a;
  const double t = ab.squaredNorm() > 0 ? std::clamp((p - a).dot(ab) / ab.squaredNorm(), 0.0, 1.0)
                                        : 0.0;
  return (p - (a + t * ab)).norm();
}

double highest_z(const std::vector<Vector3>& points) {
  double highest = -1e9;
  for (const auto& p : points) highest = std::max(highest, p.z());
  return highest;
}

// distance from p to the triangle abc in the plane, 0 inside
double distance_to_triangle(const Vector2& p, const Vector2& a, const Vector2& b,
                            const Vector2& c) {
  const double d1 = cross(a, b, p), d2 = cross(b, c, p), d3 = cross(c, a, p);
  const bool has_negative = d1 < 0 || d2 < 0 || d3 < 0;
  const bool has_positive = d1 > 0 || d2 > 0 || d3 > 0;
  if (!(has_negative && has_positive)) return 0.0;
  return std::min({distance_to_segment(p, a, b), distance_to_segment(p, b, c),
                   distance_to_segment(p, c, a)});
}

// The height over p of the triangle abc (world z, m): its plane's, with the barycentric weights
// clamped to the triangle so that a point in the pad around it takes its nearest edge's height;
// the highest corner's for a triangle seen edge on from above.
double height_over(const Vector2& p, const Vector3& a, const Vector3& b, const Vector3& c) {
  const Vector2 a2 = a.head<2>(), b2 = b.head<2>(), c2 = c.head<2>();
  const double area = cross(a2, b2, c2);
  if (std::abs(area) < 1e-12) return std::max({a.z(), b.z(), c.z()});
  const double wa = std::max(0.0, cross(b2, c2, p) / area);
  const double wb = std::max(0.0, cross(c2, a2, p) / area);
  const double wc = std::max(0.0, cross(a2, b2, p) / area);
  return (wa * a.z() + wb * b.z() + wc * c.z()) / (wa + wb + wc);
}

// Evaluates predicates on one world state; caches what it looks up.
class GoalCheck {
 public:
  GoalCheck(const World& world, const StartPositions& start)
      : world_(world), m_(world.model()), d_(world.data()), start_(start) {
    gripper_geoms_.assign(static_cast<std::size_t>(m_->ngeom), 0);
    const int gripper = mj_name2id(m_, mjOBJ_BODY, "gripper_link");
    for (int g = 0; g < m_->ngeom; ++g) {
      for (int b = m_->geom_bodyid[g]; b > 0 && gripper >= 0; b = m_->body_parentid[b]) {
        if (b == gripper) gripper_geoms_[static_cast<std::size_t>(g)] = 1;
      }
    }
    table_geom_ = mj_name2id(m_, mjOBJ_GEOM, "table");
    table_top_z_ = table_geom_ >= 0 ? d_->geom_xpos[3 * table_geom_ + 2] + m_->geom_size[3 * table_geom_ + 2]
                                    : -0.08;
  }

  /// Why the last leaf that failed did, e.g. "sushi is held by the gripper".
  const std::string& reason() const { return reason_; }

  bool holds(const Predicate& p, bool settled) {
    switch (p.type) {
      case Predicate::Type::kInside: return inside(p, settled);
      case Predicate::Type::kOn:
        return object(p.target).kind == ObjectKind::kCloth ? on_cloth(p, settled)
                                                            : on_surface(p, settled);
      case Predicate::Type::kInArea: return in_area(p, settled);
      case Predicate::Type::kDrawerOpen:
      case Predicate::Type::kDrawerClosed: return drawer(p, settled);
      case Predicate::Type::kDisplaced: return displaced(p, settled);
      case Predicate::Type::kFolded: return folded(p, settled);
      case Predicate::Type::kNot:
        return holds(p.children[0], false) ? fail(p.children[0].describe() + " holds") : true;
      case Predicate::Type::kAny:
        return std::any_of(p.children.begin(), p.children.end(),
                           [&](const Predicate& c) { return holds(c, settled); });
      case Predicate::Type::kAll:
        return std::all_of(p.children.begin(), p.children.end(),
                           [&](const Predicate& c) { return holds(c, settled); });
      case Predicate::Type::kSequence:
        return holds(p.children.back(), settled);
    }
    return false;
  }

 private:
  using GeomMask = std::vector<char>;

  const SceneObject& object(const std::string& name) const { return world_.scene().object(name); }

  bool fail(std::string why) {
    reason_ = std::move(why);
    return false;
  }

  const GeomMask& geoms_of(const std::string& name) {
    auto it = geoms_.find(name);
    if (it != geoms_.end()) return it->second;
    GeomMask mask(static_cast<std::size_t>(m_->ngeom), 0);
    for (int b : world_.object_bodies(name)) {
      for (int g = 0; g < m_->ngeom; ++g) {
        if (m_->geom_bodyid[g] == b) mask[static_cast<std::size_t>(g)] = 1;
      }
    }
    return geoms_.emplace(name, std::move(mask)).first->second;
  }

  // whether some contact between a geom of `a` and one of `b` is accepted
  template <class F>
  bool any_contact(const GeomMask& a, const GeomMask& b, F&& accept) const {
    for (int i = 0; i < d_->ncon; ++i) {
      const mjContact& c = d_->contact[i];
      const auto g1 = static_cast<std::size_t>(c.geom1), g2 = static_cast<std::size_t>(c.geom2);
      if (((a[g1] && b[g2]) || (a[g2] && b[g1])) && accept(c)) return true;
    }
    return false;
  }
  bool touching(const GeomMask& a, const GeomMask& b) const {
    return any_contact(a, b, [](const mjContact&) { return true; });
  }

  bool released(const std::string& name) { return !touching(geoms_of(name), gripper_geoms_); }

  // how deep (m, > 0 where they overlap) the deepest contact between one of `geoms` and a geom
  // outside them reaches, and that other geom (-1 if none). MuJoCo 2.2's box-box collider
  // reports half the overlap, so a floor or the table top is also checked by lowest_along().
  std::pair<double, int> deepest_penetration(const GeomMask& geoms) const {
    double deepest = 0.0;
    int other = -1;
    for (int i = 0; i < d_->ncon; ++i) {
      const mjContact& c = d_->contact[i];
      const bool first = geoms[static_cast<std::size_t>(c.geom1)] != 0;
      const bool second = geoms[static_cast<std::size_t>(c.geom2)] != 0;
      if (first == second || -c.dist <= deepest) continue;
      deepest = -c.dist;
      other = first ? c.geom2 : c.geom1;
    }
    return {deepest, other};
  }

  // how far along `up` (unit, world frame) the lowest point of the colliding ones of `geoms`
  // lies (m): with `up` the world's z, the lowest point's height
  double lowest_along(const GeomMask& geoms, const Vector3& up) const {
    double lowest = 1e9;
    for (int g = 0; g < m_->ngeom; ++g) {
      if (!geoms[static_cast<std::size_t>(g)] ||
          (m_->geom_contype[g] == 0 && m_->geom_conaffinity[g] == 0)) {
        continue;
      }
      const Eigen::Map<const Eigen::Matrix<mjtNum, 3, 3, Eigen::RowMajor>> rotation(d_->geom_xmat +
                                                                                    9 * g);
      const Vector3 u = rotation.transpose() * up;  // `up` in the geom's frame
      const Vector3 size(m_->geom_size + 3 * g);
      double below = 0.0;  // how far the geom reaches below its centre along `up`
      switch (m_->geom_type[g]) {
        case mjGEOM_SPHERE:
          below = size.x();
          break;
        case mjGEOM_CAPSULE:
          below = std::abs(u.z()) * size.y() + size.x();
          break;
        case mjGEOM_CYLINDER:
          below =
              std::abs(u.z()) * size.y() + size.x() * std::sqrt(std::max(0.0, 1 - u.z() * u.z()));
          break;
        case mjGEOM_BOX:
          below = u.cwiseAbs().dot(size);
          break;
        case mjGEOM_ELLIPSOID:
          below = u.cwiseProduct(size).norm();
          break;
        default:
          below = m_->geom_rbound[g];
          break;  // a mesh: its bounding sphere
      }
      lowest = std::min(lowest, Vector3(d_->geom_xpos + 3 * g).dot(up) - below);
    }
    return lowest;
  }

  // fails saying how deep `name` reaches into `into`
  bool sunk(const std::string& name, const std::string& into, double depth_m) {
    char by[48];
    std::snprintf(by, sizeof by, " (by %.1f mm)", 1000 * depth_m);
    return fail(name + " is sunk into " + into + by);
  }

  // the scene object a geom belongs to, else the geom's own name (the table, a wall)
  std::string owner_of(int geom) {
    for (const auto& o : world_.scene().objects) {
      if (geoms_of(o.name)[static_cast<std::size_t>(geom)]) return o.name;
    }
    const char* name = mj_id2name(m_, mjOBJ_GEOM, geom);
    return name ? name : "geom " + std::to_string(geom);
  }

  bool at_rest(const std::string& name) const {
    const SceneObject& o = object(name);
    if (o.kind == ObjectKind::kDrawer) {
      const int j = mj_name2id(m_, mjOBJ_JOINT, o.drawer_joint.c_str());
      return std::abs(d_->qvel[m_->jnt_dofadr[j]]) < kRestDrawerSpeedMps;
    }
    for (int b : world_.object_bodies(name)) {
      mjtNum velocity[6];  // angular, then linear, world frame
      mj_objectVelocity(m_, d_, mjOBJ_BODY, b, velocity, 0);
      if (Vector3(velocity[3], velocity[4], velocity[5]).norm() >= kRestLinearSpeedMps) return false;
      // a cloth's elements turn freely as it drapes; only their motion counts
      if (o.kind != ObjectKind::kCloth &&
          Vector3(velocity[0], velocity[1], velocity[2]).norm() >= kRestAngularSpeedRadps) {
        return false;
      }
    }
    return true;
  }

  // how high the cloth's highest element is above the table top (m)
  double cloth_height(const std::string& cloth) const {
    return highest_z(world_.cloth_points(cloth)) - table_top_z_;
  }
  bool lies_flat(const std::string& cloth) const {
    return cloth_height(cloth) <= kClothFlatMaxHeightM;
  }
  // most of it rests on the table (a wrinkle or a fold against something may rise above), and
  // nothing of it is held up high: not lifted, not draped over another object
  bool lies_on_table(const std::string& cloth) const {
    const auto points = world_.cloth_points(cloth);
    const auto resting = std::count_if(points.begin(), points.end(), [&](const Vector3& p) {
      return p.z() - table_top_z_ <= kClothRestingHeightM;
    });
    return 2 * resting >= static_cast<long>(points.size()) &&
           cloth_height(cloth) <= kClothOnTableMaxHeightM;
  }
  // why a cloth does not lie flat (`folded`), or on the table
  std::string not_flat(const std::string& cloth, bool folded = false) const {
    char text[64];
    std::snprintf(text, sizeof text, " (an element is %.1f cm above the table)",
                  100 * cloth_height(cloth));
    return cloth + (folded ? " does not lie flat on the table" : " does not lie on the table") +
           text;
  }

  // let go of and at rest
  bool still(const std::string& name) {
    if (!released(name)) return fail(name + " is held by the gripper");
    return at_rest(name) ? true : fail(name + " is moving");
  }

  // still and, for a cloth, lying on the table; for a rigid object, sunk into nothing (a state
  // the physics cannot rest in: pushed into the table top, through a wall or a floor)
  bool settled_object(const std::string& name) {
    if (!still(name)) return false;
    const ObjectKind kind = object(name).kind;
    if (kind == ObjectKind::kCloth) return lies_on_table(name) ? true : fail(not_flat(name));
    if (kind == ObjectKind::kDrawer) return true;
    const GeomMask& geoms = geoms_of(name);
    if (const auto [depth_m, other] = deepest_penetration(geoms); depth_m > kMaxPenetrationM) {
      return sunk(name, owner_of(other), depth_m);
    }
    if (over_table(object_centre(world_, name))) {
      const double depth_m = table_top_z_ - lowest_along(geoms, Vector3::UnitZ());
      if (depth_m > kMaxPenetrationM) return sunk(name, "table", depth_m);
    }
    return true;
  }

  bool over_table(const Vector3& p) const {
    if (table_geom_ < 0) return false;
    const auto t = static_cast<std::size_t>(table_geom_);
    return std::abs(p.x() - d_->geom_xpos[3 * t]) <= m_->geom_size[3 * t] &&
           std::abs(p.y() - d_->geom_xpos[3 * t + 1]) <= m_->geom_size[3 * t + 1];
  }

  static bool upright(const Eigen::Matrix3d& rotation) {
    return rotation.col(2).z() >= std::cos(kUprightMaxTiltRad);
  }

  // the centre within the inner radius (or box), from the floor to just above the rim: a heap
  // may stand a little proud of a shallow bowl, an object balanced on the rim is outside it
  static bool within(const World::SiteVolume& region, const Vector3& centre) {
    const Vector3 local = region.rotation.transpose() * (centre - region.center);
    const bool across = region.shape == World::SiteVolume::Shape::kCylinder
                            ? local.head<2>().norm() <= region.half_size.x()
                            : std::abs(local.x()) <= region.half_size.x() &&
                                  std::abs(local.y()) <= region.half_size.y();
    return across && local.z() >= -region.half_size.z() - kCentreBelowTopM &&
           local.z() <= region.half_size.z() + kHeapAboveRimM;
  }

  bool inside(const Predicate& p, bool settled) {
    const World::SiteVolume region = world_.site_volume(p.target + "_region");
    if (!upright(region.rotation)) return fail(p.target + " is not upright");
    if (!within(region, object_centre(world_, p.object))) {
      return fail(p.object + " is not inside " + p.target);
    }
    if (!settled || !settled_object(p.object)) return !settled;
    // not through the floor (its top is the region's bottom face)
    const Vector3 up = region.rotation.col(2);
    const double floor_depth_m =
        (region.center - region.half_size.z() * up).dot(up) - lowest_along(geoms_of(p.object), up);
    if (floor_depth_m > kMaxPenetrationM) return sunk(p.object, p.target, floor_depth_m);
    // resting on the container's floor or walls, or on something that does
    const GeomMask& container = geoms_of(p.target);
    if (touching(geoms_of(p.object), container)) return true;
    for (const auto& o : world_.scene().objects) {
      if (o.name == p.object || o.kind != ObjectKind::kRigid) continue;
      if (within(region, object_centre(world_, o.name)) &&
          touching(geoms_of(p.object), geoms_of(o.name)) &&
          touching(geoms_of(o.name), container)) {
        return true;
      }
    }
    return fail(p.object + " does not rest in " + p.target);
  }

  bool on_surface(const Predicate& p, bool settled) {
    const World::SiteVolume top = world_.site_volume(p.target + "_region");
    const double top_z = -top.half_size.z();  // the region stands on the top face
    const Vector3 local = top.rotation.transpose() * (object_centre(world_, p.object) - top.center);
    if (!upright(top.rotation)) return fail(p.target + " is not upright");
    if (local.head<2>().norm() > top.half_size.x() || local.z() < top_z - kCentreBelowTopM ||
        local.z() > top_z + kOnReachAboveM) {
      char where[96];
      std::snprintf(where, sizeof where, " (%.1f cm from its middle, %.1f cm above its top)",
                    100 * local.head<2>().norm(), 100 * (local.z() - top_z));
      return fail(p.object + " is not over " + p.target + where);
    }
    if (!settled || !settled_object(p.object)) return !settled;
    // resting on the top face itself, not on something else on the plate
    const bool on_top =
        any_contact(geoms_of(p.object), geoms_of(p.target), [&](const mjContact& c) {
          const Vector3 at = top.rotation.transpose() * (Vector3(c.pos) - top.center);
          return at.z() >= top_z - kTopFaceSlackM;
        });
    return on_top ? true : fail(p.object + " does not rest on " + p.target + "'s top");
  }

  bool on_cloth(const Predicate& p, bool settled) {
    const Vector3 centre = object_centre(world_, p.object);
    const SceneObject& cloth = object(p.target);
    const auto points = world_.cloth_points(p.target);
    const int columns = cloth.cloth_count[1];
    auto at = [&](int r, int c) -> const Vector3& { return points[r * columns + c]; };
    // over the cloth as it lies: within (a pad of) one of its cells' triangles; and the height
    // of its top layer there, the highest of those triangles (a flap folded over counts)
    const Vector2 q = centre.head<2>();
    bool over = false;
    double top_layer_z = -1e9;
    auto consider = [&](const Vector3& a, const Vector3& b, const Vector3& c) {
      if (distance_to_triangle(q, a.head<2>(), b.head<2>(), c.head<2>()) > kClothFootprintPadM) {
        return;
      }
      over = true;
      top_layer_z = std::max(top_layer_z, height_over(q, a, b, c));
    };
    for (int r = 0; r + 1 < cloth.cloth_count[0]; ++r) {
      for (int c = 0; c + 1 < columns; ++c) {
        consider(at(r, c), at(r + 1, c), at(r + 1, c + 1));
        consider(at(r, c), at(r + 1, c + 1), at(r, c + 1));
      }
    }
    if (!over || centre.z() > highest_z(points) + kOnReachAboveM) {
      return fail(p.object + " is not over " + p.target);
    }
    if (centre.z() < top_layer_z) return fail(p.object + " is under " + p.target);
    if (!settled || !settled_object(p.object)) return !settled;
    // held up by the cloth: touching it where it lies beneath, not where it lies over the object
    const GeomMask& cloth_geoms = geoms_of(p.target);
    const bool held_up = any_contact(geoms_of(p.object), cloth_geoms, [&](const mjContact& c) {
      // the normal points from geom1 to geom2: turned to point from the cloth into the object
      const bool cloth_first = cloth_geoms[static_cast<std::size_t>(c.geom1)] != 0;
      return (cloth_first ? c.frame[2] : -c.frame[2]) >= kClothSupportMinNormalZ;
    });
    return held_up ? true : fail(p.object + " does not rest on " + p.target);
  }

  bool in_area(const Predicate& p, bool settled) {
    if (const Vector3 c = object_centre(world_, p.object); !p.area.contains(c)) {
      char where[96];
      std::snprintf(where, sizeof where, " (its centre is at %.3f, %.3f, %.3f)", c.x(), c.y(), c.z());
      return fail(p.object + " is not in the area" + where);
    }
    if (!settled || !settled_object(p.object)) return !settled;
    if (object(p.object).kind == ObjectKind::kCloth) return true;  // lies flat on the table
    // on the table, directly or through a cloth lying there
    GeomMask support(static_cast<std::size_t>(m_->ngeom), 0);
    if (table_geom_ >= 0) support[static_cast<std::size_t>(table_geom_)] = 1;
    for (const auto& o : world_.scene().objects) {
      if (o.kind != ObjectKind::kCloth) continue;
      const GeomMask& cloth = geoms_of(o.name);
      for (std::size_t g = 0; g < support.size(); ++g) support[g] |= cloth[g];
    }
    return touching(geoms_of(p.object), support)
               ? true
               : fail(p.object + " does not rest on the table");
  }

  bool drawer(const Predicate& p, bool settled) {
    const double opening = world_.drawer_opening(p.object);
    const bool configured = p.type == Predicate::Type::kDrawerOpen
                                ? opening >= p.value * object(p.object).drawer_travel_m
                                : opening <= p.value;
    if (!configured) {
      return fail(p.object + (p.type == Predicate::Type::kDrawerOpen ? " is not open enough"
                                                                     : " is not closed"));
    }
    return !settled || still(p.object);
  }

  bool displaced(const Predicate& p, bool settled) {
    const Vector3 moved = object_centre(world_, p.object) - start_.at(p.object);
    if (moved.head<2>().dot(p.direction) < p.value) {
      return fail(p.object + " has not moved far enough");
    }
    return !settled || settled_object(p.object);
  }

  // The cloth as it lies: each element of each corner's flap within p.value of the element it
  // folds onto (its mirror image across the fold line), the cloth flat and its footprint shrunk
  // by the folded triangles, but not heaped smaller than a fold can make it.
  bool folded(const Predicate& p, bool settled) {
    const SceneObject& cloth = object(p.object);
    const auto points = world_.cloth_points(p.object);
    const int n = cloth.cloth_count[0] - 1;  // square, odd count: checked when parsed
    auto point = [&](int r, int c) { return points[r * (n + 1) + c]; };
    const bool to_centre = p.fold_to == "center";
    const int line = to_centre ? n / 2 : n;  // the fold line: elements with a + b == line
    for (const auto& [row, column] : p.corners) {
      // (a, b): steps from the corner along its rows and columns
      auto grid = [&](int a, int b) { return point(row == 0 ? a : n - a, column == 0 ? b : n - b); };
      for (int a = 0; a < line; ++a) {
        for (int b = 0; a + b < line; ++b) {
          const Vector3 flap = grid(a, b), under = grid(line - b, line - a);
          if ((flap - under).head<2>().norm() > p.value) {
            return fail(p.object + " corner (" + std::to_string(row) + "," +
                        std::to_string(column) + ") is not folded");
          }
        }
      }
    }
    if (!lies_flat(p.object)) return fail(not_flat(p.object, true));
    double spacing = 0.0;
    for (int r = 0; r <= n; ++r) {
      for (int c = 0; c < n; ++c) spacing += (point(r, c + 1) - point(r, c)).norm();
    }
    spacing /= (n + 1) * n;
    const double flat_area = std::pow(n * spacing, 2);
    std::vector<Vector2> footprint;
    for (const auto& e : points) footprint.push_back(e.head<2>());
    const double share = convex_hull_area(footprint) / flat_area;
    const double corners = static_cast<double>(p.corners.size());
    const double folded_share = std::max(0.5, to_centre ? 1.0 - corners / 8.0 : 1.0 - corners / 2.0);
    if (share > folded_share + kFootprintSlack) {
      return fail(p.object + " covers too much of the table for the fold");
    }
    if (share < kFoldedMinFootprint) return fail(p.object + " is heaped up, not folded");
    return !settled || still(p.object);
  }

  const World& world_;
  const mjModel* m_;
  const mjData* d_;
  const StartPositions& start_;
  GeomMask gripper_geoms_;
  std::map<std::string, GeomMask> geoms_;
  int table_geom_ = -1;
  double table_top_z_ = -0.08;
  std::string reason_;
};

}  // namespace

Eigen::Vector3d object_centre(const World& world, const std::string& name) {
  const SceneObject& o = world.scene().object(name);
  if (o.kind == ObjectKind::kCloth || o.kind == ObjectKind::kDrawer) {
    return world.object_pose(name).position_m;
  }
  return Eigen::Vector3d(world.data()->xipos + 3 * world.object_bodies(name).front());
}

StartPositions start_positions(const World& world) {
  StartPositions start;
  for (const auto& o : world.scene().objects) start[o.name] = object_centre(world, o.name);
  return start;
}

bool goal_holds(const Predicate& p, const World& world, const StartPositions& start,
                std::string* why_not) {
  GoalCheck check(world, start);
  const bool holds = check.holds(p, true);
  if (!holds && why_not) *why_not = check.reason();
  return holds;
}

}  // namespace tra::sim
