#pragma once

#include <array>
#include <cstdint>
#include <functional>
#include <map>
#include <memory>
#include <optional>
#include <random>
#include <string>
#include <vector>

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <mujoco/mujoco.h>

#include "sim/scene/scene.h"

namespace tra::sim {

/// A Bridge-style action: dx, dy, dz (m, base frame), droll, dpitch, dyaw (rad, base frame),
/// gripper (0 = closed, 1 = open).
using Action = std::array<double, 7>;

/// Proprioception: end-effector position (m), orientation roll/pitch/yaw (rad), gripper opening
/// (0 = closed, 1 = fully open).
using Proprio = std::array<double, 7>;

/// Per-step bounds on an action; a component outside them is rejected, not clipped.
struct ActionLimits {
  double max_translation_m = 0.05;
  double max_rotation_rad = 0.25;
};

/// A policy's raw action made one the world accepts: the motion clamped just inside `limits`
/// (0.999 of each bound), the gripper as given. The index of the first component that is not
/// finite instead, when one is not (-1 otherwise), for the caller's error message.
int first_non_finite(const Action& raw);
Action clamp_motion(const Action& raw, const ActionLimits& limits);

/// The box the end-effector target is kept in, base frame, metres: Bridge's bounds (x 0.10..0.45,
/// y -0.15..0.25, z -0.10..0.18) widened in y to the simulated table's span that the arm reaches
/// pointing down. Corners far from the base (x > 0.42 with |y| > 0.2, high up) are not reachable.
struct Workspace {
  Eigen::Vector3d lo{0.10, -0.22, -0.10};
  Eigen::Vector3d hi{0.45, 0.28, 0.18};
};

/// An object that a staged start (sim/staged_start.h) puts where another task's goal leaves it:
/// resting in or on `target` (a container, surface, drawer or cloth), or, with no target, on the
/// table over `area` (world x, y ranges, m).
struct StagedObject {
  std::string object;
  std::string target;
  std::optional<std::array<Range, 2>> area;
};

/// How an episode starts beyond the seed: joint positions (e.g. a drawer's opening) and, for
/// some objects, start ranges that replace the scene's (e.g. a towel that must have room to be
/// swept right).
struct StartConditions {
  std::map<std::string, double> joints;
  std::map<std::string, StartRanges> objects;
  /// Table areas (world x, y ranges, m) that no rigid object, container or surface starts over
  /// (its footprint radius included), e.g. where a task asks for something to be put down.
  /// Cloths may lie there.
  std::vector<std::array<Range, 2>> keep_clear;
  /// Rigid objects that, once every object has been drawn, are moved in or on their target
  /// (a staged start); empty for an ordinary start, which it then leaves exactly as it was.
  std::vector<StagedObject> staged;
  /// Where the end-effector starts (world frame, pointing down as at home) instead of home, once
  /// the objects are placed; where the arm cannot reach it or would touch something there, it
  /// starts at home after all (World::arm_started_away).
  std::optional<Eigen::Vector3d> arm_position;
};

/// The physics engine a World steps with. A start is settled by MuJoCo under either, so that a
/// scene and seed start from the same poses; Bullet takes over from the first step after it
/// (sim/bullet_physics.h), cloth included.
enum class Physics { kMuJoCo, kBullet };
std::string to_string(Physics physics);
/// The engine named "mujoco" or "bullet"; nullopt for any other name.
std::optional<Physics> physics_named(const std::string& name);
/// "mujoco" or "bullet"; throws InputError naming anything else.
Physics parse_physics(const std::string& name);

class BulletPhysics;

struct WorldOptions {
  double control_hz = 5.0;
  Physics physics = Physics::kMuJoCo;
  ActionLimits action_limits;
  Workspace workspace;
  double settle_s = 0.4;  ///< physics run after placing objects, before the first control step
};

/// Everything needed to re-simulate bit for bit on the same build: MuJoCo's integration state
/// (time, qpos, qvel, act, ctrl, mocap, warm start) and the controller's own state.
struct WorldState {
  std::vector<double> values;
  bool operator==(const WorldState&) const = default;
};

/// The pose of a scene object in the world frame. For a cloth the position is its centroid and
/// the orientation identity; for a drawer, the drawer body's pose.
struct ObjectPose {
  Eigen::Vector3d position_m = Eigen::Vector3d::Zero();
  Eigen::Quaterniond orientation = Eigen::Quaterniond::Identity();
};

namespace internal {
struct ModelDeleter {
  void operator()(mjModel* m) const { mj_deleteModel(m); }
};
struct DataDeleter {
  void operator()(mjData* d) const { mj_deleteData(d); }
};
}  // namespace internal
using ModelPtr = std::unique_ptr<mjModel, internal::ModelDeleter>;
using DataPtr = std::unique_ptr<mjData, internal::DataDeleter>;

/// Loads an MJCF file; throws InputError naming the file and quoting MuJoCo's message.
ModelPtr load_mjcf(const std::string& path);

/// The simulated WidowX 250 tabletop of one scene: reset to a seeded random start, step at the
/// control rate with an end-effector delta action (damped least-squares IK onto the arm's
/// position servos, gravity compensated), observe, save and restore.
///
/// Deterministic: the same build, scene, seed and actions give a bit-identical state trajectory.
/// Movable, not copyable. Not thread-safe.
class World final {
 public:
  /// Loads the scene's MJCF and resolves every name the manifest mentions; throws InputError.
  explicit World(Scene scene, WorldOptions options = {});
  World(World&&) noexcept;
  World& operator=(World&&) noexcept;
  World(const World&) = delete;
  World& operator=(const World&) = delete;
  ~World();

  /// Puts the arm at home with the gripper open, sets the start joints, draws every movable
  /// object's start pose with `seed` from its ranges (the start's, else the manifest's),
  /// rejecting overlapping draws, and lets the objects settle. Then moves each of
  /// `start.staged` in order onto its target: at a spot drawn with the seed within the target's
  /// `_region` site (its footprint radius inside a container's or drawer's walls), turned by a
  /// yaw from its start range, its lowest point just above the region's floor (or a cloth's
  /// top, or the table) and raised further until it penetrates nothing; and lets the scene settle
  /// kStagedSettleS longer. Throws InputError for a start that names an unknown joint or
  /// object, ranges in which the objects cannot be placed, or a staged object that is not a
  /// rigid one, has others resting on it or has a target that cannot hold it.
  void reset(std::uint64_t seed, const StartConditions& start = {});
  /// Whether the last reset started the arm at its start's arm_position rather than at home.
  bool arm_started_away() const { return arm_started_away_; }

  /// Advances one control period (1 / control_hz s). Throws InputError for a NaN or out-of-range
  /// action (naming the component) and SimulationError if the physics diverges (naming the scene
  /// and step); after a SimulationError the world must be reset before it is stepped again.
  void step(const Action& action);
  /// As step(action), calling `after_substep(k)` after physics substep k (1 ..
  /// substeps_per_control()), e.g. to pace the simulation to real time or to publish
  /// intermediate states for display. The callback may read the world but must not change it;
  /// the trajectory is the same as step(action)'s.
  void step(const Action& action, const std::function<void(int substep)>& after_substep);

  /// Control steps taken since the last reset.
  int step_index() const { return step_index_; }
  /// Counts control steps from 0 again, from the state the world is in (a start that was set
  /// up by driving it, e.g. EpisodeOptions::staged_by_expert).
  void restart_step_count() { step_index_ = 0; }
  std::uint64_t seed() const { return seed_; }
  double time_s() const;

  Proprio proprio() const;
  Eigen::Vector3d ee_position() const;
  Eigen::Matrix3d ee_rotation() const;
  /// Where the controller is steering the end-effector (clamped to the workspace).
  Eigen::Vector3d ee_target_position() const { return target_position_; }
  /// Mean finger opening, 0 = closed, 1 = open.
  double gripper_opening() const;

  /// Pose of a scene object; throws InputError if the scene has no such object.
  ObjectPose object_pose(const std::string& name) const;
  /// The MuJoCo body ids of a scene object: a cloth's elements, row-major over its grid, or the
  /// object's one body; throws InputError if the scene has no such object.
  std::vector<int> object_bodies(const std::string& name) const;
  /// Positions of every body of a cloth, row-major over its grid; throws InputError for others.
  std::vector<Eigen::Vector3d> cloth_points(const std::string& name) const;
  /// One body of a cloth's grid, (row, column).
  Eigen::Vector3d cloth_point(const std::string& name, int row, int column) const;
  /// A drawer's opening in metres (0 = closed).
  double drawer_opening(const std::string& name) const;
  /// The volume of a box or cylinder site (e.g. `bowl_region`): its pose, and half extents in
  /// its own frame (a cylinder's are radius, radius, half height).
  struct SiteVolume {
    enum class Shape { kBox, kCylinder };
    Eigen::Vector3d center;
    Eigen::Matrix3d rotation;
    Eigen::Vector3d half_size;
    Shape shape = Shape::kBox;
    /// Whether `p` (world frame) is inside, the volume grown by `margin_m` on every side.
    bool contains(const Eigen::Vector3d& p, double margin_m = 0.0) const;
  };
  /// The volume of a box or cylinder site; throws InputError if absent or of another type.
  SiteVolume site_volume(const std::string& site) const;
  bool has_site(const std::string& site) const;
  Eigen::Vector3d site_position(const std::string& site) const;
  Eigen::Matrix3d site_rotation(const std::string& site) const;

  /// Puts a free object (rigid, container, surface, or a cloth's root) at a pose, at rest, and
  /// recomputes the derived state. A particle cloth is laid out flat as its MJCF has it, with
  /// the centroid of its grid at the position, turned by the orientation. For tests, teleop
  /// resets and hand-built states.
  void place_object(const std::string& name, const Eigen::Vector3d& position_m,
                    const Eigen::Quaterniond& orientation = Eigen::Quaterniond::Identity());
  /// Puts each element of a particle cloth at a point (world frame, row-major as
  /// cloth_points() lists them), at rest, and recomputes the derived state: a folded, crumpled
  /// or lifted cloth for tests and hand-built states. Throws InputError for another object or
  /// a point count that is not the cloth's.
  void place_cloth_points(const std::string& name, const std::vector<Eigen::Vector3d>& points);
  /// Sets a joint's position (e.g. a drawer's `drawer_slide`), at rest; throws InputError if
  /// there is no such joint or the value is outside its range.
  void set_joint_position(const std::string& joint, double value);

  WorldState save_state() const;
  /// Restores a state from save_state() of a world of the same scene; throws InputError if the
  /// state does not fit this model.
  void restore_state(const WorldState& state);

  const Scene& scene() const { return scene_; }
  const WorldOptions& options() const { return options_; }
  const mjModel* model() const { return model_.get(); }
  const mjData* data() const { return data_.get(); }
  int substeps_per_control() const { return substeps_; }

 private:
  struct Ids;
  int body_id(const std::string& name) const;
  void place_objects(std::uint64_t seed, const StartConditions& start);
  // throws InputError unless all[index] can be staged (see reset)
  void check_staged(const std::vector<StagedObject>& all, std::size_t index) const;
  // moves a rigid object onto its staged target (see reset); derived state is left current
  void stage_object(const StagedObject& staged, std::mt19937_64& rng);
  // the world z of the lowest point of a body's collision geoms, from the current kinematics
  double lowest_point_z(int body) const;
  // Where the MJCF lays out a particle cloth's grid: the centroid of its elements.
  Eigen::Vector3d particle_cloth_layout_centroid(const std::string& name) const;
  // Lays a particle cloth's elements out as the MJCF does, turned by `orientation` about their
  // centroid and with the centroid at `position_m`, at rest; derived state is left stale.
  void place_particle_cloth(const std::string& name, const Eigen::Vector3d& position_m,
                            const Eigen::Quaterniond& orientation);
  // Puts a particle cloth's elements at `points` (row-major), at rest; derived state left stale.
  void set_particle_cloth_points(const std::string& name,
                                 const std::vector<Eigen::Vector3d>& points);
  int site_id(const std::string& site) const;
  void settle(double seconds);
  // Arm joint positions that put the end-effector at `position` with `rotation` (damped least
  // squares from `from`, on ik_data_; the closest it gets within its iterations and joint limits).
  Eigen::Matrix<double, 6, 1> solve_arm(const Eigen::Matrix<double, 6, 1>& from,
                                        const Eigen::Vector3d& position,
                                        const Eigen::Matrix3d& rotation) const;
  // Moves the arm from home so that the end-effector is at `position` (see StartConditions);
  // false, leaving it at home, where it does not get there or would touch something
  bool place_arm(const Eigen::Vector3d& position);
  // whether any arm or gripper geom touches something that is not the arm
  bool arm_touches_anything() const;
  void refresh_derived();
  void physics_substep(const Eigen::Matrix<double, 6, 1>& arm_target, double finger_target);
  void check_finite(const char* where) const;
  void validate(const Action& action) const;

  Scene scene_;
  WorldOptions options_;
  ModelPtr model_;
  DataPtr data_;
  DataPtr ik_data_;  // scratch for inverse kinematics; never stepped
  std::unique_ptr<Ids> ids_;
  int substeps_ = 100;
  int step_index_ = 0;
  std::uint64_t seed_ = 0;
  bool diverged_ = false;
  bool arm_started_away_ = false;
  Eigen::Vector3d target_position_ = Eigen::Vector3d::Zero();
  Eigen::Quaterniond target_orientation_ = Eigen::Quaterniond::Identity();
  Eigen::Matrix<double, 6, 1> arm_command_ = Eigen::Matrix<double, 6, 1>::Zero();
  double finger_command_ = 0.037;
  // with Physics::kBullet: made afresh from mjData at the first substep after the state was set
  // from outside (reset, restore, placing), so that a replay re-simulates bit for bit
  std::unique_ptr<BulletPhysics> bullet_;
  bool settling_ = false;
  void bullet_substep(const Eigen::Matrix<double, 6, 1>& arm_target, double finger_target);
};

/// How much longer (s) a staged start settles than an ordinary one: objects set down in a bowl
/// may slide down its wall to its floor.
inline constexpr double kStagedSettleS = 0.6;

/// Home joint positions of the arm (waist .. wrist_rotate), radians: ROBOT.md's usable home with
/// the wrist pitched so that the gripper points straight down, as Bridge episodes start.
inline constexpr std::array<double, 6> kArmHome = {0.0, -0.96, 1.16, 0.0, 1.3708, 0.0};
/// Finger slide joint limits (m from the gripper centre line).
inline constexpr double kFingerClosedM = 0.015;
inline constexpr double kFingerOpenM = 0.037;
/// The finger servo target at gripper action 0: below the closed limit, so a grasp squeezes.
/// Action a in [0, 1] commands kFingerCommandClosedM + a * (kFingerOpenM - kFingerCommandClosedM).
inline constexpr double kFingerCommandClosedM = 0.005;

/// Rotation from roll/pitch/yaw (extrinsic x, then y, then z) and back.
Eigen::Matrix3d rotation_from_rpy(double roll, double pitch, double yaw);
Eigen::Vector3d rpy_from_rotation(const Eigen::Matrix3d& rotation);

}  // namespace tra::sim
