#include "sim/tasks/expert.h"

#include <algorithm>
#include <cmath>
#include <numbers>
#include <random>

#include "base/unit_draw.h"
#include "sim/base/error.h"

namespace tra::sim {
namespace {

constexpr double kTableZ = -0.08;
// the finger pads reach this far below the end-effector site
constexpr double kPadReachM = 0.024;
constexpr double kLowestEeZ = kTableZ + kPadReachM + 0.003;
constexpr double kCarryZ = 0.05;
constexpr double kHoverM = 0.07;
constexpr double kOpen = 1.0;
constexpr double kClosed = 0.0;
constexpr double kYawToleranceRad = 0.05;
// room an outer pad needs around it on the table, from other objects' points
constexpr double kPadClearanceM = 0.03;
// gripper opening that lets go of a pinched cloth element without touching its neighbours
constexpr double kClothRelease = 0.55;
// how far the pads rise above a released cloth before they open wide
constexpr double kClothClearM = 0.02;
// a pad's middle is this far inside its finger's slide position
constexpr double kPadCentreInsetM = 0.006;
// distance from the gripper's centre line to the middle of a pad when the fingers are open
constexpr double kOpenPadCentreM = kFingerOpenM - kPadCentreInsetM;

double wrap_angle(double a) { return std::remainder(a, 2.0 * std::numbers::pi); }

// a yaw that makes the fingers close along `axis_yaw`'s y, or along any of its `symmetry`
// equivalent turns (0: round, any yaw); of those, the one nearest zero (the least wrist turn)
double finger_yaw(double axis_yaw, int symmetry = 2) {
  if (symmetry == 0) return 0.0;
  double best = wrap_angle(axis_yaw);
  for (int k = 1; k < symmetry; ++k) {
    const double candidate = wrap_angle(axis_yaw + k * 2.0 * std::numbers::pi / symmetry);
    if (std::abs(candidate) < std::abs(best)) best = candidate;
  }
  return best;
}

double yaw_of(const Eigen::Matrix3d& r) { return std::atan2(r(1, 0), r(0, 0)); }

Eigen::Vector3d at(const Eigen::Vector3d& xy, double z) { return {xy.x(), xy.y(), z}; }
Eigen::Vector3d at(const Eigen::Vector2d& xy, double z) { return {xy.x(), xy.y(), z}; }

// Points spread over an object's collision geoms in the table plane (each geom's centre and
// the ends of its two horizontal half-axes), world frame: enough to tell whether two objects
// laid side by side overlap.
std::vector<Eigen::Vector2d> footprint(const World& world, const std::string& name) {
  const mjModel* m = world.model();
  const mjData* d = world.data();
  const int body = world.object_bodies(name).front();
  std::vector<Eigen::Vector2d> points;
  for (int g = 0; g < m->ngeom; ++g) {
    if (m->geom_bodyid[g] != body || (m->geom_contype[g] == 0 && m->geom_conaffinity[g] == 0)) {
      continue;
    }
    const Eigen::Vector2d centre(d->geom_xpos[3 * g], d->geom_xpos[3 * g + 1]);
    points.push_back(centre);
    const double* r = d->geom_xmat + 9 * g;  // row-major: column k is the geom's axis k
    const double* size = m->geom_size + 3 * g;
    const bool capsule = m->geom_type[g] == mjGEOM_CAPSULE;
    for (int axis = 0; axis < 2; ++axis) {
      // a capsule's length is along its z; its radius spans x and y
      const int k = capsule && axis == 0 ? 2 : axis;
      const double extent = capsule ? (axis == 0 ? size[1] + size[0] : size[0]) : size[axis];
      const Eigen::Vector2d along(r[k], r[3 + k]);
      points.push_back(centre + extent * along);
      points.push_back(centre - extent * along);
    }
  }
  return points;
}

// the footprints of the objects other than `moving` (and its `target`) that could be in the way
// of putting it down: rigid objects, containers and surfaces (a cloth lies flat: no obstacle).
// With a region, only what is already in it.
std::vector<Eigen::Vector2d> obstacles(const World& world, const std::string& moving,
                                       const std::string& target,
                                       const World::SiteVolume* region = nullptr) {
  std::vector<Eigen::Vector2d> points;
  for (const auto& o : world.scene().objects) {
    if (o.name == moving || o.name == target || !o.movable() || o.kind == ObjectKind::kCloth) {
      continue;
    }
    if (region && !region->contains(world.object_pose(o.name).position_m, 0.02)) continue;
    for (const auto& p : footprint(world, o.name)) points.push_back(p);
  }
  return points;
}

// a random spot keeps at least this far from what is already there
constexpr double kRandomSpotClearanceM = 0.015;

// Of the candidate spots for `moving`'s grasp point, where to put it down. Without `rng`, the one
// where its footprint, carried there at its current yaw, keeps farthest from the obstacles: the
// first (the middle) unless another is clearly freer. With `rng`, one drawn uniformly from those
// that keep kRandomSpotClearanceM clear, or that clearest one when none does.
Eigen::Vector3d clearest_spot(const World& world, const std::string& moving,
                              const std::vector<Eigen::Vector3d>& candidates,
                              const std::vector<Eigen::Vector2d>& obstacles,
                              std::mt19937_64* rng) {
  const Eigen::Vector2d grasp = world.site_position(moving + "_grasp").head<2>();
  const std::vector<Eigen::Vector2d> shape = footprint(world, moving);
  Eigen::Vector3d best = candidates.front();
  double best_clearance = -1.0;
  std::vector<Eigen::Vector3d> clear;
  for (const auto& c : candidates) {
    double clearance = 1e9;
    for (const auto& p : shape) {
      const Eigen::Vector2d at = p - grasp + c.head<2>();
      for (const auto& q : obstacles) clearance = std::min(clearance, (q - at).norm());
    }
    if (clearance >= kRandomSpotClearanceM) clear.push_back(c);
    if (clearance > best_clearance + 0.015) {
      best_clearance = clearance;
      best = c;
    }
  }
  if (rng == nullptr || clear.empty()) return best;
  const double u = unit_draw(*rng);
  return clear[std::min(clear.size() - 1, static_cast<std::size_t>(u * static_cast<double>(clear.size())))];
}

// a grid of spots around a centre, `steps` each way, `half_x` by `half_y` at most, the centre first
std::vector<Eigen::Vector3d> spots(const Eigen::Vector3d& centre, const Eigen::Matrix3d& frame,
                                   double half_x, double half_y, int steps) {
  std::vector<Eigen::Vector3d> result = {centre};
  for (int i = -steps; i <= steps; ++i) {
    for (int j = -steps; j <= steps; ++j) {
      if (i == 0 && j == 0) continue;
      result.push_back(centre + frame * Eigen::Vector3d(half_x * i / steps, half_y * j / steps, 0));
    }
  }
  return result;
}

// where in a region to put `moving` down: the candidate spot farthest from what is in it, or a
// clear one drawn with `rng`. In a drawer only its front part, which is out of the cabinet when
// the drawer is open, counts.
Eigen::Vector3d free_spot(const World& world, const World::SiteVolume& region,
                          const std::string& moving, const std::string& target,
                          bool front_only, std::mt19937_64* rng) {
  // in a container, spots stay within 0.6 of its radius, clear of the walls; on a surface they
  // reach farther out, for room beside what is already there
  const ObjectKind kind = world.scene().object(target).kind;
  const double spread = kind == ObjectKind::kSurface                         ? 0.6
                        : region.shape == World::SiteVolume::Shape::kCylinder ? 0.43
                                                                              : 0.5;
  std::vector<Eigen::Vector3d> candidates;
  if (front_only) {
    const Eigen::Vector3d front =
        region.center + region.rotation * Eigen::Vector3d(0.04 - region.half_size.x(), 0, 0);
    candidates = spots(front, region.rotation, 0.005, region.half_size.y() * spread, 1);
  } else {
    candidates = spots(region.center, region.rotation, region.half_size.x() * spread,
                       region.half_size.y() * spread, 2);
  }
  return clearest_spot(world, moving, candidates, obstacles(world, moving, target, &region), rng);
}

// where in a table area to put `moving` down: its middle, or a spot of it clearer of others, or
// a clear one drawn with `rng`
Eigen::Vector3d free_spot(const World& world, const Area& area, const std::string& moving,
                          std::mt19937_64* rng) {
  constexpr double kMarginM = 0.015;
  const Eigen::Vector3d centre(0.5 * (area.x_m.lo + area.x_m.hi), 0.5 * (area.y_m.lo + area.y_m.hi),
                               0.0);
  const double hx = std::max(0.0, 0.5 * (area.x_m.hi - area.x_m.lo) - kMarginM);
  const double hy = std::max(0.0, 0.5 * (area.y_m.hi - area.y_m.lo) - kMarginM);
  return clearest_spot(world, moving, spots(centre, Eigen::Matrix3d::Identity(), hx, hy, 1),
                       obstacles(world, moving, ""), rng);
}

// How to pinch a cloth's corner element: centred on it, fingers closing along the grid's
// column direction (along rows the capsules nearly touch; across them there is a gap a pad
// fits in), opened just enough that the inner pad comes down in the gap beside the element
// and the outer one on the table, instead of on top of a neighbour.
struct ClothPinch {
  Eigen::Vector3d position;
  double yaw = 0.0;
  double opening = 1.0;  ///< gripper action while approaching and on release
};

ClothPinch plan_cloth_pinch(const World& world, const std::string& cloth, int row, int column) {
  const auto& object = world.scene().object(cloth);
  const int neighbour = column + 1 < object.cloth_count[1] ? column + 1 : column - 1;
  const Eigen::Vector3d here = world.cloth_point(cloth, row, column);
  const Eigen::Vector2d across = (world.cloth_point(cloth, row, neighbour) - here).head<2>();
  const double finger = 0.5 * across.norm() + kPadCentreInsetM;
  ClothPinch pinch;
  pinch.position = here;
  pinch.yaw = finger_yaw(std::atan2(across.y(), across.x()) - std::numbers::pi / 2);
  pinch.opening = std::clamp(
      (finger - kFingerCommandClosedM) / (kFingerOpenM - kFingerCommandClosedM), 0.0, 1.0);
  return pinch;
}

}  // namespace

HandoverDriver::HandoverDriver(const Task& task, std::size_t expert_stages, Driver& driver)
    : driver_(driver) {
  if (expert_stages > 0 && expert_stages >= task.expert.size()) {
    throw InputError("handing over after " + std::to_string(expert_stages) + " expert stages: task '" +
                     task.id + "' has " + std::to_string(task.expert.size()) +
                     ", so none would be left to " + driver.name());
  }
  if (expert_stages > 0) {
    expert_.emplace(std::vector<ExpertStep>(
        task.expert.begin(), task.expert.begin() + static_cast<std::ptrdiff_t>(expert_stages)));
  }
}

Action HandoverDriver::act(const World& world) {
  if (!handed_over()) {
    const Action action = expert_->act(world);
    if (!expert_->finished()) return action;
  }
  return driver_.act(world);
}

ScriptedExpert::ScriptedExpert(std::vector<ExpertStep> plan,
                               std::optional<std::uint64_t> placement_seed)
    : plan_(std::move(plan)) {
  if (plan_.empty()) throw InputError("scripted expert: the plan is empty");
  if (placement_seed) placement_rng_.emplace(*placement_seed ^ 0x506c'6163'6553'706fULL);
}

std::string ScriptedExpert::phase() const {
  if (finished_) return "finished";
  static constexpr const char* kNames[] = {"pick_place", "open_drawer", "close_drawer", "sweep",
                                           "fold"};
  const ExpertStep& s = plan_[primitive_];
  std::string text = std::string(kNames[static_cast<int>(s.kind)]) + " " + s.object;
  if (planned_ && waypoint_ < waypoints_.size()) text += ": " + waypoints_[waypoint_].label;
  return text;
}

std::vector<ScriptedExpert::Waypoint> ScriptedExpert::plan_primitive(const ExpertStep& s,
                                                                     const World& world) {
  std::mt19937_64* rng = placement_rng_ ? &*placement_rng_ : nullptr;
  std::vector<Waypoint> w;
  auto add = [&](Eigen::Vector3d p, double yaw, double gripper, std::string label,
                 double tolerance = 0.01, int hold = 0, int max_steps = 15) {
    p.z() = std::max(p.z(), kLowestEeZ);
    w.push_back({p, yaw, gripper, tolerance, hold, max_steps, std::move(label)});
  };

  switch (s.kind) {
    case ExpertStep::Kind::kPickPlace: {
      const Eigen::Vector3d grasp = world.site_position(s.object + "_grasp");
      const double yaw = finger_yaw(yaw_of(world.site_rotation(s.object + "_grasp")),
                                    world.scene().object(s.object).grasp_symmetry);
      const double grasp_z = std::max(grasp.z(), kLowestEeZ);
      const double height_above_support = grasp_z - kTableZ;

      Eigen::Vector3d place;
      double support_z = kTableZ;
      if (s.area) {
        place = free_spot(world, *s.area, s.object, rng);
      } else if (world.scene().object(s.target).kind == ObjectKind::kCloth) {
        place = world.object_pose(s.target).position_m;
        for (const auto& p : world.cloth_points(s.target)) support_z = std::max(support_z, p.z());
      } else {
        const World::SiteVolume region = world.site_volume(s.target + "_region");
        place = free_spot(world, region, s.object, s.target,
                          world.scene().object(s.target).kind == ObjectKind::kDrawer, rng);
        support_z = region.center.z() - region.half_size.z();
      }
      const double place_z = support_z + height_above_support + 0.015;
      const double carry_z = std::max({kCarryZ, grasp_z + 0.08, place_z + 0.04});

      add(at(grasp, grasp_z + kHoverM), yaw, kOpen, "above");
      add(at(grasp, grasp_z), yaw, kOpen, "descend", 0.006);
      add(at(grasp, grasp_z), yaw, kClosed, "grasp", 0.02, 3);
      add(at(grasp, carry_z), yaw, kClosed, "lift", 0.02);
      add(at(place, carry_z), yaw, kClosed, "carry", 0.015, 0, 20);
      add(at(place, place_z), yaw, kClosed, "lower", 0.01);
      add(at(place, place_z), yaw, kOpen, "release", 0.03, 2);
      add(at(place, carry_z), yaw, kOpen, "retreat", 0.02);
      break;
    }
    case ExpertStep::Kind::kOpenDrawer:
    case ExpertStep::Kind::kCloseDrawer: {
      const Eigen::Vector3d handle = world.site_position(s.object + "_handle");
      const double opening = world.drawer_opening(s.object);
      const double travel = world.scene().object(s.object).drawer_travel_m;
      // the handle moves in -x as the drawer opens
      const double goal_opening = s.kind == ExpertStep::Kind::kOpenDrawer ? travel : 0.0;
      const double overshoot = s.kind == ExpertStep::Kind::kOpenDrawer ? 0.005 : -0.005;
      const Eigen::Vector3d goal =
          handle - Eigen::Vector3d(goal_opening - opening + overshoot, 0.0, 0.0);
      add(at(handle, handle.z() + kHoverM), 0.0, kOpen, "above handle");
      add(handle, 0.0, kOpen, "descend", 0.006);
      add(handle, 0.0, kClosed, "grasp handle", 0.02, 3);
      add(goal, 0.0, kClosed, s.kind == ExpertStep::Kind::kOpenDrawer ? "pull" : "push", 0.008, 1,
          20);
      add(goal, 0.0, kOpen, "release", 0.03, 2);
      add(at(goal, goal.z() + kHoverM), 0.0, kOpen, "retreat", 0.02);
      break;
    }
    case ExpertStep::Kind::kSweep: {
      // pinch the middle element of the cloth's side that faces the sweep and drag it. The
      // fingers close across that side, centred just outside it: the outer pad lands on the
      // table, the inner one in the gap behind the edge row instead of on top of an element
      const auto& cloth = world.scene().object(s.object);
      const int last_row = cloth.cloth_count[0] - 1, last_column = cloth.cloth_count[1] - 1;
      const int mid_row = last_row / 2, mid_column = last_column / 2;
      const std::array<std::array<int, 4>, 4> sides = {
          {{0, mid_column, 1, mid_column},
           {last_row, mid_column, last_row - 1, mid_column},
           {mid_row, 0, mid_row, 1},
           {mid_row, last_column, mid_row, last_column - 1}}};
      Eigen::Vector2d normal = s.direction;
      double spacing = 0.0, best = -2.0;
      std::size_t side = 0;
      for (std::size_t k = 0; k < sides.size(); ++k) {
        const auto& [r, c, inner_r, inner_c] = sides[k];
        const Eigen::Vector2d out =
            (world.cloth_point(s.object, r, c) - world.cloth_point(s.object, inner_r, inner_c))
                .head<2>();
        if (out.normalized().dot(s.direction) > best) {
          best = out.normalized().dot(s.direction);
          normal = out.normalized();
          spacing = out.norm();
          side = k;
        }
      }
      // the inner pad midway between the edge row and the next, the outer one on the table
      const double centre_offset = kOpenPadCentreM - 0.5 * spacing;
      // along that side, the element whose outer pad lands clearest of other objects (a
      // neighbouring cloth may reach up to this one), the middle one when it is clear
      std::vector<Eigen::Vector2d> obstacles;
      for (const auto& o : world.scene().objects) {
        if (o.name == s.object || !o.movable()) continue;
        if (o.kind == ObjectKind::kCloth) {
          for (const auto& p : world.cloth_points(o.name)) obstacles.push_back(p.head<2>());
        } else {
          obstacles.push_back(world.object_pose(o.name).position_m.head<2>());
        }
      }
      auto clearance = [&](const Eigen::Vector3d& element) {
        const Eigen::Vector2d outer_pad =
            element.head<2>() + normal * (centre_offset + kOpenPadCentreM);
        double nearest = 1e9;
        for (const auto& q : obstacles) nearest = std::min(nearest, (q - outer_pad).norm());
        return nearest;
      };
      const bool along_columns = side < 2;  // sides 0 and 1 fix the row
      const int length = along_columns ? last_column : last_row;
      const auto [side_row, side_column, unused_r, unused_c] = sides[side];
      Eigen::Vector3d pinch = world.cloth_point(s.object, side_row, side_column);
      double clearest = clearance(pinch);
      for (int k = 1; k < length && clearest < kPadClearanceM; ++k) {
        const Eigen::Vector3d element = along_columns ? world.cloth_point(s.object, side_row, k)
                                                      : world.cloth_point(s.object, k, side_column);
        if (const double c = clearance(element); c > clearest) {
          clearest = c;
          pinch = element;
        }
      }
      pinch.head<2>() += normal * centre_offset;
      Eigen::Vector3d goal = pinch;
      goal.head<2>() += s.direction * (s.distance_m + 0.02);
      const double yaw = finger_yaw(std::atan2(normal.y(), normal.x()) - std::numbers::pi / 2);
      const double drag_z = kLowestEeZ + 0.004;
      add(at(pinch, kLowestEeZ + kHoverM), yaw, kOpen, "above edge");
      add(at(pinch, kLowestEeZ), yaw, kOpen, "descend", 0.006, 0, 6);
      add(at(pinch, kLowestEeZ), yaw, kClosed, "pinch", 0.02, 3);
      add(at(goal, drag_z), yaw, kClosed, "drag", 0.012, 0, 25);
      w.back().max_move_m = 0.03;  // slowly, so the element does not slip out
      // open only a little: fully open pads would press into the next row and lift the cloth;
      // then rise a little, slowly, and open wide above the cloth, so that an element caught
      // between the pads falls back instead of being carried off
      // (where the drag ends out of reach, each of these gives up after a few steps)
      add(at(goal, drag_z), yaw, kClothRelease, "release", 0.03, 2, 5);
      add(at(goal, drag_z + kClothClearM), yaw, kClothRelease, "lift clear", 0.006, 0, 4);
      w.back().max_move_m = 0.01;
      add(at(goal, drag_z + kClothClearM), yaw, kOpen, "open", 0.03, 2, 4);
      add(at(goal, kLowestEeZ + kHoverM), yaw, kOpen, "retreat", 0.02);
      break;
    }
    case ExpertStep::Kind::kFoldCorner: {
      const auto& cloth = world.scene().object(s.object);
      const ClothPinch pinch = plan_cloth_pinch(world, s.object, s.corner[0], s.corner[1]);
      // the centre is the grid's middle element: the mean of the points moves toward every
      // corner already folded in
      const Eigen::Vector3d goal =
          s.fold_to == "center"
              ? world.cloth_point(s.object, cloth.cloth_count[0] / 2, cloth.cloth_count[1] / 2)
              : world.cloth_point(s.object, cloth.cloth_count[0] - 1 - s.corner[0],
                                  cloth.cloth_count[1] - 1 - s.corner[1]);
      // the corner turns over the fold line (halfway to the goal) on a half circle, the way a
      // flap of cloth folds; carried along a chord it is pulled taut and drags the rest of the
      // cloth, and the flaps already folded, along the table. The wrist keeps its yaw: the
      // cloth's particles carry no orientation to turn over
      const Eigen::Vector2d to_goal = (goal - pinch.position).head<2>();
      const Eigen::Vector2d hinge = pinch.position.head<2>() + 0.5 * to_goal;
      const double radius = 0.5 * to_goal.norm();
      add(at(pinch.position, kLowestEeZ + kHoverM), pinch.yaw, pinch.opening, "above corner");
      add(at(pinch.position, kLowestEeZ), pinch.yaw, pinch.opening, "descend", 0.006, 0, 6);
      add(at(pinch.position, kLowestEeZ), pinch.yaw, kClosed, "pinch", 0.02, 3);
      constexpr int kArcPoints = 6;
      for (int k = 1; k <= kArcPoints; ++k) {
        const double angle = std::numbers::pi * k / (kArcPoints + 1);
        const Eigen::Vector2d xy = hinge - std::cos(angle) * 0.5 * to_goal;
        add(at(xy, kLowestEeZ + radius * std::sin(angle)), pinch.yaw, kClosed,
            k == 1 ? "lift corner" : "fold over", 0.015, 0, 6);
      }
      // lay the corner down on one layer of cloth, not into it: lower, it pushes the flaps
      // already folded aside
      const double lay_z = kLowestEeZ + 0.016;
      add(at(goal, lay_z), pinch.yaw, kClosed, "lay down", 0.012, 0, 8);
      // open only as far as the pinch did: wider, the pads would press into the next row
      add(at(goal, lay_z), pinch.yaw, pinch.opening, "release", 0.03, 2);
      add(at(goal, kLowestEeZ + kHoverM), pinch.yaw, pinch.opening, "retreat", 0.02);
      break;
    }
  }
  return w;
}

std::vector<ScriptedExpert::Waypoint> ScriptedExpert::plan_next(const World& world) {
  std::vector<Waypoint> w = plan_primitive(plan_[primitive_], world);
  if (primitive_ + 1 == plan_.size()) {
    // success needs the scene settled for a few steps: stay clear and still until it can be
    Waypoint wait = w.back();
    wait.label = "wait for the scene to settle";
    wait.stay = true;
    wait.hold_steps = 2 * kSettledSteps + 2;
    w.push_back(wait);
  }
  return w;
}

Action ScriptedExpert::act(const World& world) {
  const double gripper_now = world.gripper_opening() > 0.5 ? kOpen : kClosed;
  if (finished_) return {0, 0, 0, 0, 0, 0, gripper_now};
  if (!planned_) {
    waypoints_ = plan_next(world);
    waypoint_ = 0;
    steps_on_waypoint_ = held_ = 0;
    planned_ = true;
  }

  // advance past waypoints that are reached (and held) or that take too long
  for (;;) {
    const Waypoint& wp = waypoints_[waypoint_];
    // reached: in place and turned to the waypoint's yaw (a pinch needs the fingers aligned)
    const double yaw_error = wrap_angle(wp.yaw - rpy_from_rotation(world.ee_rotation()).z());
    const bool reached = wp.stay || ((world.ee_position() - wp.position).norm() < wp.tolerance_m &&
                                     std::abs(yaw_error) < kYawToleranceRad);
    const bool done = reached ? held_++ >= wp.hold_steps : steps_on_waypoint_++ >= wp.max_steps;
    if (!done) break;
    steps_on_waypoint_ = held_ = 0;
    if (++waypoint_ < waypoints_.size()) continue;
    if (++primitive_ == plan_.size()) {
      finished_ = true;
      return {0, 0, 0, 0, 0, 0, gripper_now};
    }
    waypoints_ = plan_next(world);
    waypoint_ = 0;
  }

  const Waypoint& wp = waypoints_[waypoint_];
  if (wp.stay) return {0, 0, 0, 0, 0, 0, wp.gripper};
  const ActionLimits& limits = world.options().action_limits;
  const double max_move = std::min(wp.max_move_m, limits.max_translation_m * 0.999);
  const double max_turn = limits.max_rotation_rad * 0.999;
  const Eigen::Vector3d move =
      (wp.position - world.ee_target_position()).cwiseMax(-max_move).cwiseMin(max_move);
  const Eigen::Vector3d rpy = rpy_from_rotation(world.ee_rotation());
  auto turn = [&](double angle) { return std::clamp(angle, -max_turn, max_turn); };
  return {move.x(),        move.y(),        move.z(), turn(-rpy.x()), turn(-rpy.y()),
          turn(wrap_angle(wp.yaw - rpy.z())), wp.gripper};
}

}  // namespace tra::sim
