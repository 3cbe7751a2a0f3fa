#include "sim/physics/world.h"

#include "sim/physics/bullet_physics.h"

#include <algorithm>
#include <bit>
#include <cmath>
#include <optional>
#include <random>
#include <sstream>

#include "base/unit_draw.h"
#include "bullet_cloth.h"
#include "sim/base/error.h"

namespace tra::sim {
namespace {

constexpr std::array<const char*, 6> kArmJoints = {"waist",        "shoulder",    "elbow",
                                                   "forearm_roll", "wrist_angle", "wrist_rotate"};
constexpr std::array<const char*, 7> kActionNames = {"dx",     "dy",   "dz",     "droll",
                                                     "dpitch", "dyaw", "gripper"};
constexpr double kStateVersion = 1.0;
// Bullet's collision margin (sim/src/bullet_physics.cc): how far apart it may rest two bodies
constexpr double kBulletRestingGapM = 0.001;

using Vector6d = Eigen::Matrix<double, 6, 1>;
using Matrix6d = Eigen::Matrix<double, 6, 6>;

// uniform in [lo, hi], identical on every platform
double uniform(std::mt19937_64& rng, const Range& range) {
  return range.lo + (range.hi - range.lo) * unit_draw(rng);
}

Eigen::Vector3d vec3(const mjtNum* p) { return {p[0], p[1], p[2]}; }

Eigen::Matrix3d mat3(const mjtNum* m) {
  Eigen::Matrix3d r;
  r << m[0], m[1], m[2], m[3], m[4], m[5], m[6], m[7], m[8];
  return r;
}

// A body's slide joints along the world's x, y and z, when the body hangs off the world body by
// exactly those three joints (the elements of a 2D grid composite).
std::optional<std::array<int, 3>> world_axis_slides(const mjModel* m, int body) {
  const Eigen::Quaterniond frame(m->body_quat[4 * body], m->body_quat[4 * body + 1],
                                 m->body_quat[4 * body + 2], m->body_quat[4 * body + 3]);
  if (m->body_parentid[body] != 0 || m->body_jntnum[body] != 3 ||
      !frame.isApprox(Eigen::Quaterniond::Identity())) {
    return std::nullopt;
  }
  std::array<int, 3> joints{};
  for (int k = 0; k < 3; ++k) {
    const int jnt = m->body_jntadr[body] + k;
    if (m->jnt_type[jnt] != mjJNT_SLIDE) return std::nullopt;
    const Eigen::Vector3d axis(m->jnt_axis[3 * jnt], m->jnt_axis[3 * jnt + 1],
                               m->jnt_axis[3 * jnt + 2]);
    if (!axis.isApprox(Eigen::Vector3d::Unit(k))) return std::nullopt;
    joints[k] = jnt;
  }
  return joints;
}

}  // namespace

struct World::Ids {
  std::array<int, 6> arm_joint{};
  std::array<int, 6> arm_qpos{};
  std::array<int, 6> arm_dof{};
  std::array<int, 6> arm_actuator{};
  std::array<double, 6> arm_kp{};
  std::array<double, 6> arm_lo{}, arm_hi{};
  std::array<int, 2> finger_qpos{};
  std::array<int, 2> finger_actuator{};
  int ee_site = -1;
  std::map<std::string, int> free_qpos;                  // movable object -> qpos address
  std::map<std::string, std::vector<int>> cloth_bodies;  // cloth -> bodies, row-major
  // particle cloth (MuJoCo 2D grid composite) -> per element, its x, y, z slide joints; such a
  // cloth has no free root and is placed element by element
  std::map<std::string, std::vector<std::array<int, 3>>> cloth_slides;
  std::map<std::string, int> drawer_qpos;  // drawer -> qpos address
};

ModelPtr load_mjcf(const std::string& path) {
  char error[1024] = "";
  ModelPtr model(mj_loadXML(path.c_str(), nullptr, error, sizeof error));
  if (!model) throw InputError("MJCF '" + path + "': " + error);
  return model;
}

World::World(Scene scene, WorldOptions options)
    : scene_(std::move(scene)), options_(options), ids_(std::make_unique<Ids>()) {
  const std::string context = "scene '" + scene_.name + "'";
  model_ = load_mjcf(scene_.mjcf_path.string());
  data_.reset(mj_makeData(model_.get()));
  ik_data_.reset(mj_makeData(model_.get()));
  const mjModel* m = model_.get();

  const double substeps = 1.0 / (options_.control_hz * m->opt.timestep);
  substeps_ = static_cast<int>(std::lround(substeps));
  if (options_.control_hz <= 0 || std::abs(substeps - substeps_) > 1e-6 || substeps_ < 1) {
    throw InputError(context + ": control rate " + std::to_string(options_.control_hz) +
                     " Hz is not a whole divisor of the physics rate");
  }

  auto joint = [&](const std::string& name) {
    const int id = mj_name2id(m, mjOBJ_JOINT, name.c_str());
    if (id < 0) throw InputError(context + ": MJCF has no joint '" + name + "'");
    return id;
  };
  auto actuator = [&](const std::string& name) {
    const int id = mj_name2id(m, mjOBJ_ACTUATOR, name.c_str());
    if (id < 0) throw InputError(context + ": MJCF has no actuator '" + name + "'");
    return id;
  };
  for (int i = 0; i < 6; ++i) {
    const int j = joint(kArmJoints[i]);
    ids_->arm_joint[i] = j;
    ids_->arm_qpos[i] = m->jnt_qposadr[j];
    ids_->arm_dof[i] = m->jnt_dofadr[j];
    ids_->arm_lo[i] = m->jnt_range[2 * j];
    ids_->arm_hi[i] = m->jnt_range[2 * j + 1];
    ids_->arm_actuator[i] = actuator(kArmJoints[i]);
    ids_->arm_kp[i] = m->actuator_gainprm[ids_->arm_actuator[i] * mjNGAIN];
  }
  const std::array<const char*, 2> fingers = {"left_finger", "right_finger"};
  for (int i = 0; i < 2; ++i) {
    ids_->finger_qpos[i] = m->jnt_qposadr[joint(fingers[i])];
    ids_->finger_actuator[i] = actuator(fingers[i]);
  }
  ids_->ee_site = mj_name2id(m, mjOBJ_SITE, "ee");
  if (ids_->ee_site < 0) throw InputError(context + ": MJCF has no site 'ee'");

  for (const auto& object : scene_.objects) {
    const std::string object_context = context + ": object '" + object.name + "'";
    switch (object.kind) {
      case ObjectKind::kDrawer:
        ids_->drawer_qpos[object.name] = m->jnt_qposadr[joint(object.drawer_joint)];
        break;
      case ObjectKind::kCloth: {
        std::vector<int> bodies;
        std::vector<std::array<int, 3>> slides;
        int free_joint = -1;
        for (int r = 0; r < object.cloth_count[0]; ++r) {
          for (int c = 0; c < object.cloth_count[1]; ++c) {
            const std::string body =
                object.name + "B" + std::to_string(r) + "_" + std::to_string(c);
            const int id = mj_name2id(m, mjOBJ_BODY, body.c_str());
            if (id < 0)
              throw InputError(object_context + ": MJCF has no cloth body '" + body + "'");
            bodies.push_back(id);
            for (int k = 0; k < m->body_jntnum[id]; ++k) {
              const int jnt = m->body_jntadr[id] + k;
              if (m->jnt_type[jnt] == mjJNT_FREE) free_joint = jnt;
            }
            if (auto axes = world_axis_slides(m, id)) slides.push_back(*axes);
          }
        }
        if (free_joint >= 0) {
          ids_->free_qpos[object.name] = m->jnt_qposadr[free_joint];
        } else if (slides.size() == bodies.size()) {
          ids_->cloth_slides[object.name] = std::move(slides);
        } else {
          throw InputError(object_context +
                           ": cloth has neither a free root body nor x, y, z slide joints on "
                           "every element (a 2D grid composite in the world body)");
        }
        ids_->cloth_bodies[object.name] = std::move(bodies);
        break;
      }
      default: {
        const int j = joint(object.name);
        if (m->jnt_type[j] != mjJNT_FREE) {
          throw InputError(object_context + ": joint '" + object.name + "' is not a free joint");
        }
        ids_->free_qpos[object.name] = m->jnt_qposadr[j];
        body_id(object.name);
        break;
      }
    }
  }
  if (options_.physics == Physics::kBullet) {
    // a cloth composite Bullet cannot read is named now, not at the first step
    try {
      find_cloth_grids(m);
    } catch (const InputError& e) {
      throw InputError(context + ": " + e.what());
    }
    // Bullet rests bodies up to its collision margin apart, where MuJoCo would see no contact:
    // MuJoCo reports contacts within that distance (for the predicates), and a gap as wide keeps
    // them out of its own solver, so the settling that MuJoCo still does is unchanged.
    for (int g = 0; g < model_->ngeom; ++g) {
      model_->geom_margin[g] += kBulletRestingGapM;
      model_->geom_gap[g] += kBulletRestingGapM;
    }
  }
  reset(0);
}

World::World(World&&) noexcept = default;
World& World::operator=(World&&) noexcept = default;
World::~World() = default;

int World::body_id(const std::string& name) const {
  const int id = mj_name2id(model_.get(), mjOBJ_BODY, name.c_str());
  if (id < 0) throw InputError("scene '" + scene_.name + "': MJCF has no body '" + name + "'");
  return id;
}

double World::time_s() const { return data_->time; }

void World::reset(std::uint64_t seed, const StartConditions& start) {
  const mjModel* m = model_.get();
  mjData* d = data_.get();
  mj_resetData(m, d);
  for (int i = 0; i < 6; ++i) d->qpos[ids_->arm_qpos[i]] = kArmHome[i];
  for (int q : ids_->finger_qpos) d->qpos[q] = kFingerOpenM;
  // joints first, so that objects placed in a drawer ride in it where it starts
  for (const auto& [name, value] : start.joints) {
    const int j = mj_name2id(m, mjOBJ_JOINT, name.c_str());
    if (j < 0) {
      throw InputError("scene '" + scene_.name + "': initial state names unknown joint '" + name +
                       "'");
    }
    d->qpos[m->jnt_qposadr[j]] = value;
  }
  place_objects(seed, start);
  mj_forward(m, d);
  for (int i = 0; i < 6; ++i) arm_command_[i] = kArmHome[i];
  arm_started_away_ = start.arm_position && place_arm(*start.arm_position);

  seed_ = seed;
  step_index_ = 0;
  diverged_ = false;
  finger_command_ = kFingerOpenM;
  settle(start.staged.empty() ? options_.settle_s : options_.settle_s + kStagedSettleS);
  target_position_ = ee_position();
  target_orientation_ = Eigen::Quaterniond(ee_rotation());
}

void World::place_objects(std::uint64_t seed, const StartConditions& start) {
  const mjModel* m = model_.get();
  mjData* d = data_.get();
  std::mt19937_64 rng(seed);
  for (const auto& [name, ranges] : start.objects) {
    if (!scene_.has_object(name) || !scene_.object(name).movable()) {
      throw InputError("scene '" + scene_.name + "': start ranges given for '" + name +
                       "', which is not a movable object of the scene");
    }
  }
  for (std::size_t i = 0; i < start.staged.size(); ++i) check_staged(start.staged, i);
  auto ranges_of = [&](const SceneObject& o) -> const StartRanges& {
    const auto it = start.objects.find(o.name);
    return it == start.objects.end() ? o.start : it->second;
  };

  struct Placement {
    Eigen::Vector2d xy;
    Eigen::Vector2d offset;  // from the MJCF position
    double radius;
  };
  std::map<std::string, Placement> placed;
  auto place = [&](const SceneObject& o, const Eigen::Vector2d& xy, double yaw) {
    if (ids_->cloth_slides.count(o.name) > 0) {
      const Eigen::Vector3d laid_out = particle_cloth_layout_centroid(o.name);
      place_particle_cloth(o.name, {xy.x(), xy.y(), laid_out.z()},
                           Eigen::Quaterniond(Eigen::AngleAxisd(yaw, Eigen::Vector3d::UnitZ())));
      placed[o.name] = {xy, xy - laid_out.head<2>(), o.radius_m};
      return;
    }
    const int adr = ids_->free_qpos.at(o.name);
    const Eigen::Vector2d original(m->qpos0[adr], m->qpos0[adr + 1]);
    d->qpos[adr] = xy.x();
    d->qpos[adr + 1] = xy.y();
    const Eigen::Quaterniond q0(m->qpos0[adr + 3], m->qpos0[adr + 4], m->qpos0[adr + 5],
                                m->qpos0[adr + 6]);
    const Eigen::Quaterniond q =
        Eigen::Quaterniond(Eigen::AngleAxisd(yaw, Eigen::Vector3d::UnitZ())) * q0;
    d->qpos[adr + 3] = q.w();
    d->qpos[adr + 4] = q.x();
    d->qpos[adr + 5] = q.y();
    d->qpos[adr + 6] = q.z();
    placed[o.name] = {xy, xy - original, o.radius_m};
  };

  // independent objects first, kept apart by rejection sampling (starting over when an object
  // finds no room); dependents ride on their parent
  constexpr int kAttempts = 1000;
  constexpr int kTriesPerObject = 100;
  bool complete = false;
  for (int attempt = 0; attempt < kAttempts && !complete; ++attempt) {
    placed.clear();
    complete = true;
    for (const auto& o : scene_.objects) {
      if (!o.movable() || o.on || o.in) continue;
      bool fitted = false;
      for (int tries = 0; tries < kTriesPerObject && !fitted; ++tries) {
        const StartRanges& r = ranges_of(o);
        const Eigen::Vector2d xy(uniform(rng, r.x_m), uniform(rng, r.y_m));
        const double yaw = uniform(rng, r.yaw_rad);
        fitted = std::all_of(placed.begin(), placed.end(), [&](const auto& other) {
          return (other.second.xy - xy).norm() >= other.second.radius + o.radius_m;
        });
        if (o.kind != ObjectKind::kCloth) {
          fitted = fitted && std::none_of(start.keep_clear.begin(), start.keep_clear.end(),
                                          [&](const std::array<Range, 2>& area) {
                                            const Eigen::Vector2d nearest(
                                                std::clamp(xy.x(), area[0].lo, area[0].hi),
                                                std::clamp(xy.y(), area[1].lo, area[1].hi));
                                            return (nearest - xy).norm() < o.radius_m;
                                          });
        }
        if (fitted) place(o, xy, yaw);
      }
      if (!fitted) {
        complete = false;
        break;
      }
    }
  }
  if (!complete) {
    throw InputError("scene '" + scene_.name +
                     "': cannot place the objects apart from each other within their start "
                     "ranges (seed " +
                     std::to_string(seed) + ")");
  }
  for (const auto& o : scene_.objects) {
    if (!o.movable() || !(o.on || o.in)) continue;
    const StartRanges& r = ranges_of(o);
    Eigen::Vector2d xy(uniform(rng, r.x_m), uniform(rng, r.y_m));
    const double yaw = uniform(rng, r.yaw_rad);
    if (o.on) {
      xy += placed.at(*o.on).offset;
    } else {
      const int drawer_body = body_id(*o.in);
      mj_kinematics(m, d);
      xy += Eigen::Vector2d(d->xpos[3 * drawer_body], d->xpos[3 * drawer_body + 1]);
    }
    place(o, xy, yaw);
  }
  // a staged start: drawn on after the ordinary draws, which it leaves as they were
  for (const auto& staged : start.staged) stage_object(staged, rng);
}

void World::check_staged(const std::vector<StagedObject>& all, std::size_t index) const {
  const StagedObject& staged = all[index];
  const std::string context = "scene '" + scene_.name + "': staged object '" + staged.object + "'";
  if (!scene_.has_object(staged.object) ||
      scene_.object(staged.object).kind != ObjectKind::kRigid) {
    throw InputError(context + ": not a rigid object of the scene");
  }
  for (const auto& o : scene_.objects) {
    if (o.on == staged.object || o.in == staged.object) {
      throw InputError(context + ": '" + o.name + "' starts on it");
    }
  }
  for (std::size_t j = 0; j < index; ++j) {
    if (all[j].object == staged.object) throw InputError(context + ": staged twice");
  }
  if (staged.target.empty()) {
    if (!staged.area) throw InputError(context + ": has neither a target nor an area");
    return;
  }
  if (!scene_.has_object(staged.target)) {
    throw InputError(context + ": unknown target '" + staged.target + "'");
  }
  const ObjectKind kind = scene_.object(staged.target).kind;
  if (kind == ObjectKind::kRigid) {
    throw InputError(context + ": target '" + staged.target +
                     "' is not a container, surface, drawer or cloth");
  }
  if (kind != ObjectKind::kCloth && !has_site(staged.target + "_region")) {
    throw InputError(context + ": target '" + staged.target + "' has no site '" + staged.target +
                     "_region'");
  }
}

double World::lowest_point_z(int body) const {
  const mjModel* m = model_.get();
  const mjData* d = data_.get();
  double lowest = d->xpos[3 * body + 2];
  bool any = false;
  for (int g = 0; g < m->ngeom; ++g) {
    if (m->geom_bodyid[g] != body || (m->geom_contype[g] == 0 && m->geom_conaffinity[g] == 0)) {
      continue;
    }
    const double z = d->geom_xpos[3 * g + 2];
    const double* size = m->geom_size + 3 * g;
    const double* r = d->geom_xmat + 9 * g + 6;  // row z of the row-major rotation
    double below = 0.0;                          // how far the geom reaches below its centre
    switch (m->geom_type[g]) {
      case mjGEOM_SPHERE:
        below = size[0];
        break;
      case mjGEOM_CAPSULE:
        below = std::abs(r[2]) * size[1] + size[0];
        break;
      case mjGEOM_CYLINDER:
        below = std::abs(r[2]) * size[1] + size[0] * std::sqrt(std::max(0.0, 1.0 - r[2] * r[2]));
        break;
      case mjGEOM_BOX:
        below = std::abs(r[0]) * size[0] + std::abs(r[1]) * size[1] + std::abs(r[2]) * size[2];
        break;
      case mjGEOM_ELLIPSOID:
        below = std::hypot(r[0] * size[0], r[1] * size[1], r[2] * size[2]);
        break;
      default:  // a mesh or another shape: its bounding sphere
        below = m->geom_rbound[g];
        break;
    }
    lowest = any ? std::min(lowest, z - below) : z - below;
    any = true;
  }
  return lowest;
}

void World::stage_object(const StagedObject& staged, std::mt19937_64& rng) {
  const mjModel* m = model_.get();
  mjData* d = data_.get();
  const SceneObject& object = scene_.object(staged.object);
  const int body = body_id(staged.object);
  const int adr = ids_->free_qpos.at(staged.object);
  mj_kinematics(m, d);

  // the other objects (not cloths, which things may lie on) a spot must keep clear of, by
  // their footprint radii; in a target, only those already in it
  std::optional<SiteVolume> region;
  if (!staged.target.empty() && scene_.object(staged.target).kind != ObjectKind::kCloth) {
    region = site_volume(staged.target + "_region");
  }
  auto clearance = [&](const Eigen::Vector2d& xy) {
    double nearest = 1e9;
    for (const auto& o : scene_.objects) {
      if (o.name == staged.object || o.name == staged.target || !o.movable() ||
          o.kind == ObjectKind::kCloth) {
        continue;
      }
      const Eigen::Vector3d p = vec3(d->xpos + 3 * body_id(o.name));
      if (region && !region->contains(p, 0.02)) continue;
      nearest = std::min(nearest, (p.head<2>() - xy).norm() - o.radius_m - object.radius_m);
    }
    return nearest;
  };
  // of a few spots drawn from `draw`, the first clear of the others, else the clearest
  auto pick = [&](const std::function<Eigen::Vector2d()>& draw) {
    constexpr int kSpots = 24;
    Eigen::Vector2d best = draw();
    double best_clearance = clearance(best);
    for (int k = 1; k < kSpots && best_clearance < 0.0; ++k) {
      const Eigen::Vector2d xy = draw();
      if (const double c = clearance(xy); c > best_clearance) {
        best = xy;
        best_clearance = c;
      }
    }
    return best;
  };

  Eigen::Vector2d xy;
  std::optional<double> floor_z;  // none: at the height the ordinary draw left it
  auto draw_spot = [&] {
    if (staged.target.empty()) {
      // over a table area, its footprint inside it as far as the area allows
      const auto& [x, y] = *staged.area;
      auto shrunk = [&](const Range& r) {
        const double middle = 0.5 * (r.lo + r.hi);
        const double half = std::max(0.0, 0.5 * (r.hi - r.lo) - object.radius_m);
        return Range{middle - half, middle + half};
      };
      const Range sx = shrunk(x), sy = shrunk(y);
      xy = pick([&] { return Eigen::Vector2d(uniform(rng, sx), uniform(rng, sy)); });
      if (const int table = mj_name2id(m, mjOBJ_GEOM, "table"); table >= 0) {
        floor_z = d->geom_xpos[3 * table + 2] + m->geom_size[3 * table + 2];
      }
    } else if (!region) {
      // on a cloth as it lies: near its middle, above its highest element
      const std::vector<Eigen::Vector3d> points = cloth_points(staged.target);
      Eigen::Vector3d centroid = Eigen::Vector3d::Zero();
      double top = -1e9;
      for (const auto& p : points) {
        centroid += p;
        top = std::max(top, p.z());
      }
      centroid /= static_cast<double>(points.size());
      // an element's centre is its middle: the cloth's top is a geom's radius above it
      const int element = ids_->cloth_bodies.at(staged.target).front();
      double thickness = 0.0;
      for (int g = 0; g < m->ngeom; ++g) {
        if (m->geom_bodyid[g] == element) thickness = std::max(thickness, m->geom_size[3 * g]);
      }
      top += thickness;
      const Range jitter{-0.02, 0.02};
      xy = pick([&] {
        return Eigen::Vector2d(centroid.x() + uniform(rng, jitter),
                               centroid.y() + uniform(rng, jitter));
      });
      floor_z = top;
    } else {
      // within the region: the footprint inside a container's or drawer's walls; on a surface the
      // centre may go out to half the footprint from the edge, leaving room beside it
      const bool surface = scene_.object(staged.target).kind == ObjectKind::kSurface;
      const double inset = surface ? 0.5 * object.radius_m : object.radius_m;
      const Range unit{-1.0, 1.0};
      xy = pick([&] {
        Eigen::Vector3d local = Eigen::Vector3d::Zero();
        if (region->shape == SiteVolume::Shape::kCylinder) {
          const double reach = std::max(0.0, region->half_size.x() - inset);
          do {  // uniform over the disc
            local.head<2>() = Eigen::Vector2d(uniform(rng, unit), uniform(rng, unit));
          } while (local.head<2>().squaredNorm() > 1.0);
          local.head<2>() *= reach;
        } else {
          local.x() = std::max(0.0, region->half_size.x() - inset) * uniform(rng, unit);
          local.y() = std::max(0.0, region->half_size.y() - inset) * uniform(rng, unit);
        }
        return Eigen::Vector2d((region->center + region->rotation * local).head<2>());
      });
      floor_z =
          (region->center + region->rotation * Eigen::Vector3d(0, 0, -region->half_size.z())).z();
    }
  };

  // set down turned by its yaw, upright as the MJCF has it, its lowest point just above the floor,
  // then lifted until it penetrates nothing; false where lifting cannot clear it (the spot
  // overlaps a wall sideways, as a plate beside the cabinet may leave it)
  auto set_down = [&](double yaw) {
    const Eigen::Quaterniond q0(m->qpos0[adr + 3], m->qpos0[adr + 4], m->qpos0[adr + 5],
                                m->qpos0[adr + 6]);
    const Eigen::Quaterniond q =
        Eigen::Quaterniond(Eigen::AngleAxisd(yaw, Eigen::Vector3d::UnitZ())) * q0;
    const double pose[7] = {xy.x(), xy.y(), d->qpos[adr + 2], q.w(), q.x(), q.y(), q.z()};
    std::copy(pose, pose + 7, d->qpos + adr);
    for (int j = 0; j < m->njnt; ++j) {
      if (m->jnt_qposadr[j] == adr) mju_zero(d->qvel + m->jnt_dofadr[j], 6);
    }
    constexpr double kDropM = 0.002;
    if (floor_z) {
      mj_kinematics(m, d);
      d->qpos[adr + 2] += *floor_z + kDropM - lowest_point_z(body);
    }
    // then up until it penetrates nothing (a wall it leans on, an object staged before it)
    constexpr int kLifts = 50;
    for (int lift = 0; lift < kLifts; ++lift) {
      mj_fwdPosition(m, d);
      double deepest = 0.0;
      for (int i = 0; i < d->ncon; ++i) {
        const mjContact& c = d->contact[i];
        if (m->geom_bodyid[c.geom1] == body || m->geom_bodyid[c.geom2] == body) {
          deepest = std::min(deepest, c.dist);
        }
      }
      if (deepest > -1e-4) return true;
      d->qpos[adr + 2] += -deepest + 0.001;
    }
    return false;
  };

  constexpr int kSpotTries = 8;
  for (int attempt = 0; attempt < kSpotTries; ++attempt) {
    const double yaw = uniform(rng, object.start.yaw_rad);  // drawn first, as before retries
    draw_spot();
    if (set_down(yaw)) return;
  }
  throw InputError("scene '" + scene_.name + "': cannot set staged object '" + staged.object +
                   "' down on '" + staged.target + "' without it penetrating something");
}

Eigen::Vector3d World::particle_cloth_layout_centroid(const std::string& name) const {
  Eigen::Vector3d centroid = Eigen::Vector3d::Zero();
  const std::vector<int>& bodies = ids_->cloth_bodies.at(name);
  for (int body : bodies) centroid += Eigen::Vector3d(model_->body_pos + 3 * body);
  return centroid / static_cast<double>(bodies.size());
}

void World::place_particle_cloth(const std::string& name, const Eigen::Vector3d& position_m,
                                 const Eigen::Quaterniond& orientation) {
  const mjModel* m = model_.get();
  const Eigen::Vector3d centroid = particle_cloth_layout_centroid(name);
  const Eigen::Matrix3d rotation = orientation.normalized().toRotationMatrix();
  std::vector<Eigen::Vector3d> points;
  for (int body : ids_->cloth_bodies.at(name)) {
    points.push_back(position_m + rotation * (Eigen::Vector3d(m->body_pos + 3 * body) - centroid));
  }
  set_particle_cloth_points(name, points);
}

void World::set_particle_cloth_points(const std::string& name,
                                      const std::vector<Eigen::Vector3d>& points) {
  const mjModel* m = model_.get();
  const std::vector<int>& bodies = ids_->cloth_bodies.at(name);
  const auto& slides = ids_->cloth_slides.at(name);
  for (std::size_t i = 0; i < bodies.size(); ++i) {
    // an element's slides move it from where the MJCF puts it
    const Eigen::Vector3d shift = points[i] - Eigen::Vector3d(m->body_pos + 3 * bodies[i]);
    for (int k = 0; k < 3; ++k) {
      data_->qpos[m->jnt_qposadr[slides[i][k]]] = shift[k];
      data_->qvel[m->jnt_dofadr[slides[i][k]]] = 0.0;
    }
  }
}

void World::settle(double seconds) {
  const int steps = static_cast<int>(std::lround(seconds / model_->opt.timestep));
  settling_ = true;  // MuJoCo settles under either engine: the same start for both
  for (int i = 0; i < steps; ++i) physics_substep(arm_command_, finger_command_);
  settling_ = false;
  bullet_.reset();
  check_finite("settling");
  refresh_derived();
}

void World::refresh_derived() {
  // a substep leaves positions, contacts and velocities as they were before its integration;
  // recompute them for the state a control step ends in, as restore_state() does, so that what
  // is observed and scored is a function of the saved state. The next substep recomputes them
  // all itself, so the trajectory is unchanged
  mj_fwdPosition(model_.get(), data_.get());
  mj_fwdVelocity(model_.get(), data_.get());
}

// The arm's servo controls (clamped into their ranges) and the fingers' target into mjData::ctrl,
// as either engine reads them.
static void set_servo_controls(const mjModel* m, mjData* d, const std::array<int, 6>& arm_actuators,
                               const std::array<int, 2>& finger_actuators,
                               const Eigen::Matrix<double, 6, 1>& arm_ctrl, double finger_target) {
  for (int i = 0; i < 6; ++i) {
    const int a = arm_actuators[static_cast<std::size_t>(i)];
    d->ctrl[a] =
        std::clamp(arm_ctrl[i], m->actuator_ctrlrange[2 * a], m->actuator_ctrlrange[2 * a + 1]);
  }
  for (int a : finger_actuators) d->ctrl[a] = finger_target;
}

std::string to_string(Physics physics) { return physics == Physics::kBullet ? "bullet" : "mujoco"; }

std::optional<Physics> physics_named(const std::string& name) {
  if (name == "mujoco") return Physics::kMuJoCo;
  if (name == "bullet") return Physics::kBullet;
  return std::nullopt;
}

Physics parse_physics(const std::string& name) {
  if (const auto physics = physics_named(name)) return *physics;
  throw InputError("--physics: expected mujoco or bullet, got '" + name + "'");
}

void World::bullet_substep(const Vector6d& arm_target, double finger_target) {
  const mjModel* m = model_.get();
  mjData* d = data_.get();
  if (!bullet_) {
    mj_forward(m, d);
    bullet_ = std::make_unique<BulletPhysics>(m);
    bullet_->pull(d);
  }
  // Bullet's servos hold against gravity themselves: the targets go in unshifted
  set_servo_controls(m, d, ids_->arm_actuator, ids_->finger_actuator, arm_target, finger_target);
  bullet_->step(d);
  bullet_->push(d);
  d->time += m->opt.timestep;
}

void World::physics_substep(const Vector6d& arm_target, double finger_target) {
  if (options_.physics == Physics::kBullet && !settling_)
    return bullet_substep(arm_target, finger_target);
  const mjModel* m = model_.get();
  mjData* d = data_.get();
  // step1 computes the bias forces of the current state; the servo targets are shifted by
  // them so that gravity is compensated exactly and the result depends on the state alone
  mj_step1(m, d);
  Vector6d shifted = arm_target;
  for (int i = 0; i < 6; ++i) shifted[i] += d->qfrc_bias[ids_->arm_dof[i]] / ids_->arm_kp[i];
  set_servo_controls(m, d, ids_->arm_actuator, ids_->finger_actuator, shifted, finger_target);
  mj_step2(m, d);
}

int first_non_finite(const Action& raw) {
  for (int i = 0; i < 7; ++i) {
    if (!std::isfinite(raw[static_cast<std::size_t>(i)])) return i;
  }
  return -1;
}

Action clamp_motion(const Action& raw, const ActionLimits& limits) {
  Action action = raw;
  for (std::size_t i = 0; i < 6; ++i) {
    const double bound = 0.999 * (i < 3 ? limits.max_translation_m : limits.max_rotation_rad);
    action[i] = std::clamp(raw[i], -bound, bound);
  }
  return action;
}

void World::validate(const Action& action) const {
  for (int i = 0; i < 7; ++i) {
    const double v = action[i];
    const double limit =
        i < 3 ? options_.action_limits.max_translation_m : options_.action_limits.max_rotation_rad;
    const double lo = i < 6 ? -limit : 0.0;
    const double hi = i < 6 ? limit : 1.0;
    if (!std::isfinite(v) || v < lo || v > hi) {
      std::ostringstream message;
      message << "scene '" << scene_.name << "': step " << step_index_ << ": action[" << i << "] ("
              << kActionNames[i] << ") = " << v << " is "
              << (std::isfinite(v) ? "outside" : "not a number in") << " [" << lo << ", " << hi
              << "]" << (i < 3 ? " m" : (i < 6 ? " rad" : ""));
      throw InputError(message.str());
    }
  }
}

bool World::arm_touches_anything() const {
  const mjModel* m = model_.get();
  const mjData* d = data_.get();
  const int shoulder = m->jnt_bodyid[ids_->arm_joint[0]];
  auto on_arm = [&](int geom) {
    for (int body = m->geom_bodyid[geom]; body > 0; body = m->body_parentid[body]) {
      if (body == shoulder) return true;
    }
    return false;
  };
  for (int i = 0; i < d->ncon; ++i) {
    const mjContact& c = d->contact[i];
    if (c.dist < 1e-3 && on_arm(c.geom1) != on_arm(c.geom2)) return true;
  }
  return false;
}

bool World::place_arm(const Eigen::Vector3d& position) {
  const mjModel* m = model_.get();
  mjData* d = data_.get();
  const Vector6d home = arm_command_;  // reset has just put the arm there
  const Eigen::Matrix3d pointing = ee_rotation();
  const Vector6d q = solve_arm(home, position, pointing);
  for (int i = 0; i < 6; ++i) d->qpos[ids_->arm_qpos[i]] = q[i];
  mj_forward(m, d);
  if ((ee_position() - position).norm() < 5e-3 && !arm_touches_anything()) {
    arm_command_ = q;
    return true;
  }
  for (int i = 0; i < 6; ++i) d->qpos[ids_->arm_qpos[i]] = home[i];
  mj_forward(m, d);
  return false;
}

Vector6d World::solve_arm(const Vector6d& from, const Eigen::Vector3d& position,
                          const Eigen::Matrix3d& rotation) const {
  // damped least squares from `from`, on a scratch copy of the state
  const mjModel* m = model_.get();
  mjData* ik = ik_data_.get();
  mju_copy(ik->qpos, data_->qpos, m->nq);
  Vector6d q = from;
  constexpr int kMaxIterations = 30;
  constexpr double kDamping = 0.005;
  for (int iteration = 0; iteration < kMaxIterations; ++iteration) {
    for (int i = 0; i < 6; ++i) ik->qpos[ids_->arm_qpos[i]] = q[i];
    mj_kinematics(m, ik);
    const Eigen::Vector3d site = vec3(ik->site_xpos + 3 * ids_->ee_site);
    Vector6d error;
    error.head<3>() = position - site;
    const Eigen::AngleAxisd rotation_error(rotation *
                                           mat3(ik->site_xmat + 9 * ids_->ee_site).transpose());
    error.tail<3>() = rotation_error.angle() * rotation_error.axis();
    if (error.head<3>().norm() < 3e-4 && error.tail<3>().norm() < 2e-3) break;
    // the arm is a chain of hinges: each column is its axis, and the axis crossed with the
    // lever to the site (cheaper than mj_jacSite, which needs mj_comPos first)
    Matrix6d jacobian;
    for (int i = 0; i < 6; ++i) {
      const int j = ids_->arm_joint[i];
      const Eigen::Vector3d axis = vec3(ik->xaxis + 3 * j);
      jacobian.block<3, 1>(0, i) = axis.cross(site - vec3(ik->xanchor + 3 * j));
      jacobian.block<3, 1>(3, i) = axis;
    }
    const Matrix6d damped =
        jacobian * jacobian.transpose() + kDamping * kDamping * Matrix6d::Identity();
    Vector6d dq = jacobian.transpose() * damped.ldlt().solve(error);
    const double largest = dq.cwiseAbs().maxCoeff();
    if (largest > 0.3) dq *= 0.3 / largest;
    q += dq;
    for (int i = 0; i < 6; ++i) q[i] = std::clamp(q[i], ids_->arm_lo[i], ids_->arm_hi[i]);
  }
  return q;
}

void World::step(const Action& action) { step(action, {}); }

void World::step(const Action& action, const std::function<void(int substep)>& after_substep) {
  if (diverged_) {
    throw SimulationError("scene '" + scene_.name + "': the simulation diverged at step " +
                          std::to_string(step_index_) + "; reset before stepping again");
  }
  validate(action);

  // re-anchor a target the arm could not follow (blocked, out of reach), so it cannot wind up
  const Eigen::Vector3d position = ee_position();
  if ((target_position_ - position).norm() > 0.03) target_position_ = position;
  const Eigen::Quaterniond orientation(ee_rotation());
  if (target_orientation_.angularDistance(orientation) > 0.2) target_orientation_ = orientation;

  target_position_ = (target_position_ + Eigen::Vector3d(action[0], action[1], action[2]))
                         .cwiseMax(options_.workspace.lo)
                         .cwiseMin(options_.workspace.hi);
  target_orientation_ =
      Eigen::Quaterniond(rotation_from_rpy(action[3], action[4], action[5])) * target_orientation_;
  target_orientation_.normalize();

  const Vector6d q =
      solve_arm(arm_command_, target_position_, target_orientation_.toRotationMatrix());

  const double finger_target =
      kFingerCommandClosedM + action[6] * (kFingerOpenM - kFingerCommandClosedM);
  // ramp the servo targets over most of the period for smooth motion, then hold
  const Vector6d start = arm_command_;
  const int ramp = std::max(1, substeps_ * 3 / 4);
  for (int k = 1; k <= substeps_; ++k) {
    const double alpha = std::min(1.0, static_cast<double>(k) / ramp);
    physics_substep(start + alpha * (q - start), finger_target);
    if (after_substep) after_substep(k);
  }
  arm_command_ = q;
  finger_command_ = finger_target;
  check_finite("stepping");
  refresh_derived();
  ++step_index_;
}

void World::check_finite(const char* where) const {
  const mjData* d = data_.get();
  const mjModel* m = model_.get();
  std::string problem;
  for (int w : {mjWARN_BADQPOS, mjWARN_BADQVEL, mjWARN_BADQACC}) {
    if (d->warning[w].number > 0) problem = "MuJoCo reset the state after a bad value";
  }
  for (int i = 0; i < m->nv && problem.empty(); ++i) {
    if (!std::isfinite(d->qvel[i]) || std::abs(d->qvel[i]) > 1e3) {
      problem = "velocity of dof " + std::to_string(i) + " is " + std::to_string(d->qvel[i]);
    }
  }
  for (int i = 0; i < m->nq && problem.empty(); ++i) {
    if (!std::isfinite(d->qpos[i])) problem = "position " + std::to_string(i) + " is not finite";
  }
  if (problem.empty()) return;
  const_cast<World*>(this)->diverged_ = true;
  throw SimulationError("scene '" + scene_.name + "': step " + std::to_string(step_index_) +
                        ": simulation diverged while " + where + " (" + problem + ")");
}

Eigen::Vector3d World::ee_position() const { return vec3(data_->site_xpos + 3 * ids_->ee_site); }

Eigen::Matrix3d World::ee_rotation() const { return mat3(data_->site_xmat + 9 * ids_->ee_site); }

double World::gripper_opening() const {
  const double mean = 0.5 * (data_->qpos[ids_->finger_qpos[0]] + data_->qpos[ids_->finger_qpos[1]]);
  return std::clamp((mean - kFingerClosedM) / (kFingerOpenM - kFingerClosedM), 0.0, 1.0);
}

Proprio World::proprio() const {
  const Eigen::Vector3d p = ee_position();
  const Eigen::Vector3d rpy = rpy_from_rotation(ee_rotation());
  return {p.x(), p.y(), p.z(), rpy.x(), rpy.y(), rpy.z(), gripper_opening()};
}

ObjectPose World::object_pose(const std::string& name) const {
  const SceneObject& object = scene_.object(name);
  ObjectPose pose;
  if (object.kind == ObjectKind::kCloth) {
    for (const auto& p : cloth_points(name)) pose.position_m += p;
    pose.position_m /= static_cast<double>(ids_->cloth_bodies.at(name).size());
    return pose;
  }
  const int body = body_id(name);
  pose.position_m = vec3(data_->xpos + 3 * body);
  const mjtNum* q = data_->xquat + 4 * body;
  pose.orientation = Eigen::Quaterniond(q[0], q[1], q[2], q[3]);
  return pose;
}

std::vector<int> World::object_bodies(const std::string& name) const {
  scene_.object(name);  // throws for an unknown object
  const auto it = ids_->cloth_bodies.find(name);
  return it != ids_->cloth_bodies.end() ? it->second : std::vector<int>{body_id(name)};
}

std::vector<Eigen::Vector3d> World::cloth_points(const std::string& name) const {
  auto it = ids_->cloth_bodies.find(name);
  if (it == ids_->cloth_bodies.end()) {
    throw InputError("scene '" + scene_.name + "': '" + name + "' is not a cloth");
  }
  std::vector<Eigen::Vector3d> points;
  points.reserve(it->second.size());
  for (int body : it->second) points.push_back(vec3(data_->xpos + 3 * body));
  return points;
}

Eigen::Vector3d World::cloth_point(const std::string& name, int row, int column) const {
  const SceneObject& object = scene_.object(name);
  if (object.kind != ObjectKind::kCloth || row < 0 || column < 0 || row >= object.cloth_count[0] ||
      column >= object.cloth_count[1]) {
    throw InputError("scene '" + scene_.name + "': cloth '" + name + "' has no point (" +
                     std::to_string(row) + ", " + std::to_string(column) + ")");
  }
  const int body = ids_->cloth_bodies.at(name)[row * object.cloth_count[1] + column];
  return vec3(data_->xpos + 3 * body);
}

double World::drawer_opening(const std::string& name) const {
  auto it = ids_->drawer_qpos.find(name);
  if (it == ids_->drawer_qpos.end()) {
    throw InputError("scene '" + scene_.name + "': '" + name + "' is not a drawer");
  }
  return data_->qpos[it->second];
}

bool World::SiteVolume::contains(const Eigen::Vector3d& p, double margin_m) const {
  const Eigen::Vector3d local = rotation.transpose() * (p - center);
  if (shape == Shape::kCylinder) {
    return local.head<2>().norm() <= half_size.x() + margin_m &&
           std::abs(local.z()) <= half_size.z() + margin_m;
  }
  return (local.cwiseAbs().array() <= (half_size.array() + margin_m)).all();
}

bool World::has_site(const std::string& site) const {
  return mj_name2id(model_.get(), mjOBJ_SITE, site.c_str()) >= 0;
}

int World::site_id(const std::string& site) const {
  const int id = mj_name2id(model_.get(), mjOBJ_SITE, site.c_str());
  if (id < 0) throw InputError("scene '" + scene_.name + "': MJCF has no site '" + site + "'");
  return id;
}

World::SiteVolume World::site_volume(const std::string& site) const {
  const mjModel* m = model_.get();
  const int id = site_id(site);
  SiteVolume volume{vec3(data_->site_xpos + 3 * id), mat3(data_->site_xmat + 9 * id),
                    vec3(m->site_size + 3 * id)};
  if (m->site_type[id] == mjGEOM_CYLINDER) {
    volume.shape = SiteVolume::Shape::kCylinder;
    volume.half_size = {m->site_size[3 * id], m->site_size[3 * id], m->site_size[3 * id + 1]};
  } else if (m->site_type[id] != mjGEOM_BOX) {
    throw InputError("scene '" + scene_.name + "': site '" + site +
                     "' must be a box or a cylinder to bound a volume");
  }
  return volume;
}

Eigen::Vector3d World::site_position(const std::string& site) const {
  return vec3(data_->site_xpos + 3 * site_id(site));
}

Eigen::Matrix3d World::site_rotation(const std::string& site) const {
  return mat3(data_->site_xmat + 9 * site_id(site));
}

void World::place_object(const std::string& name, const Eigen::Vector3d& position_m,
                         const Eigen::Quaterniond& orientation) {
  bullet_.reset();  // the state is set from outside: Bullet starts afresh from it
  const mjModel* m = model_.get();
  if (ids_->cloth_slides.count(name) > 0) {
    place_particle_cloth(name, position_m, orientation);
    mj_forward(m, data_.get());
    return;
  }
  auto it = ids_->free_qpos.find(name);
  if (it == ids_->free_qpos.end()) {
    throw InputError("scene '" + scene_.name + "': '" + name + "' is not a free object");
  }
  mjData* d = data_.get();
  const int adr = it->second;
  const Eigen::Quaterniond q = orientation.normalized();
  const double values[7] = {position_m.x(), position_m.y(), position_m.z(), q.w(),
                            q.x(),          q.y(),          q.z()};
  std::copy(values, values + 7, d->qpos + adr);
  for (int j = 0; j < m->njnt; ++j) {
    if (m->jnt_qposadr[j] == adr) mju_zero(d->qvel + m->jnt_dofadr[j], 6);
  }
  mj_forward(m, d);
}

void World::place_cloth_points(const std::string& name,
                               const std::vector<Eigen::Vector3d>& points) {
  bullet_.reset();  // the state is set from outside: Bullet starts afresh from it
  if (ids_->cloth_slides.count(name) == 0) {
    throw InputError("scene '" + scene_.name + "': '" + name + "' is not a particle cloth");
  }
  const std::size_t elements = ids_->cloth_bodies.at(name).size();
  if (points.size() != elements) {
    throw InputError("scene '" + scene_.name + "': cloth '" + name + "' has " +
                     std::to_string(elements) + " elements, not " + std::to_string(points.size()));
  }
  set_particle_cloth_points(name, points);
  mj_forward(model_.get(), data_.get());
}

void World::set_joint_position(const std::string& joint, double value) {
  bullet_.reset();  // the state is set from outside: Bullet starts afresh from it
  const mjModel* m = model_.get();
  const int j = mj_name2id(m, mjOBJ_JOINT, joint.c_str());
  if (j < 0) throw InputError("scene '" + scene_.name + "': MJCF has no joint '" + joint + "'");
  if (m->jnt_limited[j] && (value < m->jnt_range[2 * j] || value > m->jnt_range[2 * j + 1])) {
    throw InputError("scene '" + scene_.name + "': joint '" + joint + "' position " +
                     std::to_string(value) + " is outside its range");
  }
  data_->qpos[m->jnt_qposadr[j]] = value;
  data_->qvel[m->jnt_dofadr[j]] = 0.0;
  mj_forward(m, data_.get());
}

WorldState World::save_state() const {
  const mjModel* m = model_.get();
  const mjData* d = data_.get();
  WorldState state;
  auto& v = state.values;
  v.reserve(16 + 2 * m->nq + 2 * m->nv + m->na + m->nu + 7 * m->nmocap + 20);
  auto put = [&](const mjtNum* p, int n) { v.insert(v.end(), p, p + n); };
  v.insert(v.end(), {kStateVersion, double(m->nq), double(m->nv), double(m->na), double(m->nu),
                     double(m->nmocap), d->time});
  put(d->qpos, m->nq);
  put(d->qvel, m->nv);
  put(d->act, m->na);
  put(d->ctrl, m->nu);
  put(d->qacc_warmstart, m->nv);
  put(d->mocap_pos, 3 * m->nmocap);
  put(d->mocap_quat, 4 * m->nmocap);
  v.push_back(static_cast<double>(step_index_));
  v.push_back(std::bit_cast<double>(seed_));
  v.push_back(diverged_ ? 1.0 : 0.0);
  v.insert(v.end(), target_position_.data(), target_position_.data() + 3);
  v.insert(v.end(), target_orientation_.coeffs().data(), target_orientation_.coeffs().data() + 4);
  v.insert(v.end(), arm_command_.data(), arm_command_.data() + 6);
  v.push_back(finger_command_);
  return state;
}

void World::restore_state(const WorldState& state) {
  bullet_.reset();  // the state is set from outside: Bullet starts afresh from it
  const mjModel* m = model_.get();
  mjData* d = data_.get();
  const auto& v = state.values;
  const std::size_t expected =
      7 + m->nq + 2 * m->nv + m->na + m->nu + 7 * m->nmocap + 3 + 3 + 4 + 6 + 1;
  if (v.size() != expected || v[0] != kStateVersion || v[1] != m->nq || v[2] != m->nv ||
      v[3] != m->na || v[4] != m->nu || v[5] != m->nmocap) {
    throw InputError("scene '" + scene_.name + "': state of " + std::to_string(v.size()) +
                     " values does not fit this model (expected " + std::to_string(expected) + ")");
  }
  std::size_t at = 6;
  d->time = v[at++];
  auto get = [&](mjtNum* p, int n) {
    std::copy(v.begin() + static_cast<long>(at), v.begin() + static_cast<long>(at + n), p);
    at += static_cast<std::size_t>(n);
  };
  get(d->qpos, m->nq);
  get(d->qvel, m->nv);
  get(d->act, m->na);
  get(d->ctrl, m->nu);
  get(d->qacc_warmstart, m->nv);
  get(d->mocap_pos, 3 * m->nmocap);
  get(d->mocap_quat, 4 * m->nmocap);
  step_index_ = static_cast<int>(v[at++]);
  seed_ = std::bit_cast<std::uint64_t>(v[at++]);
  diverged_ = v[at++] != 0.0;
  get(target_position_.data(), 3);
  get(target_orientation_.coeffs().data(), 4);
  get(arm_command_.data(), 6);
  finger_command_ = v[at++];
  mj_forward(m, d);
  // forward normalised the free joints' quaternions in qpos and overwrote the warm start with
  // its own solve; put the saved values back so that stepping continues bit for bit
  std::copy(v.begin() + 7, v.begin() + static_cast<long>(7 + m->nq), d->qpos);
  std::copy(v.begin() + static_cast<long>(7 + m->nq + m->nv + m->na + m->nu),
            v.begin() + static_cast<long>(7 + m->nq + 2 * m->nv + m->na + m->nu),
            d->qacc_warmstart);
}

Eigen::Matrix3d rotation_from_rpy(double roll, double pitch, double yaw) {
  return (Eigen::AngleAxisd(yaw, Eigen::Vector3d::UnitZ()) *
          Eigen::AngleAxisd(pitch, Eigen::Vector3d::UnitY()) *
          Eigen::AngleAxisd(roll, Eigen::Vector3d::UnitX()))
      .toRotationMatrix();
}

Eigen::Vector3d rpy_from_rotation(const Eigen::Matrix3d& r) {
  const double pitch = std::asin(std::clamp(-r(2, 0), -1.0, 1.0));
  return {std::atan2(r(2, 1), r(2, 2)), pitch, std::atan2(r(1, 0), r(0, 0))};
}

}  // namespace tra::sim
