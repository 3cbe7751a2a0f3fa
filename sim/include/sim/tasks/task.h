#pragma once

#include <array>
#include <filesystem>
#include <map>
#include <optional>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "sim/physics/world.h"
#include "sim/scene/scene.h"

namespace tra::sim {

/// An axis-aligned box over the table, world frame, metres (z unbounded unless given).
struct Area {
  Range x_m, y_m;
  Range z_m{-1e9, 1e9};
  bool contains(const Eigen::Vector3d& p) const {
    return p.x() >= x_m.lo && p.x() <= x_m.hi && p.y() >= y_m.lo && p.y() <= y_m.hi &&
           p.z() >= z_m.lo && p.z() <= z_m.hi;
  }
};

/// A success predicate over simulator state, as written in a task file. An object's position
/// is its centre of mass (a cloth's: the centroid of its elements).
///
/// A positive leaf holds only when its configuration holds and the scene is settled: every
/// object the leaf names is released (no contact with the gripper), at rest (see kRest*),
/// supported by its target and, unless it is a cloth, sunk into nothing (see
/// kMaxPenetrationM). Under `not` only the configuration is asked for ("the mushroom is not
/// inside the drawer" holds while it is carried). See goal_holds().
struct Predicate {
  enum class Type {
    kInside,        ///< object inside `target`'s region (container or drawer) below the rim, the
                    ///< container upright, the object touching it
    kOn,            ///< on `target`: resting on a surface's top face over it, or over a cloth's
                    ///< elements as they lie now, above its top layer there and held up by it
    kInArea,        ///< object over `area` of the table, resting on the table (or a cloth on it)
    kDrawerOpen,    ///< drawer `object` open by at least `value` x its travel
    kDrawerClosed,  ///< drawer `object` open by at most `value` m
    kDisplaced,     ///< object moved at least `value` m along `direction` since the start; a
                    ///< cloth must lie flat on the table
    kFolded,        ///< each of `corners` of cloth `object` folded to its middle (or opposite
                    ///< corner) as it lies now: every element of the flap within `value` m of
                    ///< the element it folds onto, the cloth flat and its footprint shrunk
    kNot,
    kAny,       ///< at least one child holds
    kAll,       ///< every child holds at the same time
    kSequence,  ///< every child holds, each one reached after the one before it
  };
  Type type = Type::kAll;
  std::string object;
  std::string target;
  Area area;
  double value = 0.0;
  Eigen::Vector2d direction = Eigen::Vector2d::Zero();  ///< unit vector
  std::vector<std::array<int, 2>> corners;              ///< (row, column) of a cloth's grid
  std::string fold_to;                                  ///< "center" or "opposite"
  std::vector<Predicate> children;

  /// A short human-readable statement, e.g. "mushroom inside drawer".
  std::string describe() const;
};

/// One motion primitive of the scripted expert's plan for a task.
struct ExpertStep {
  enum class Kind { kPickPlace, kOpenDrawer, kCloseDrawer, kSweep, kFoldCorner };
  Kind kind = Kind::kPickPlace;
  std::string object;                   ///< what is grasped, pushed or folded
  std::string target;                   ///< pick_place: where it goes (an object), if not `area`
  std::optional<Area> area;             ///< pick_place: a table area instead of an object
  Eigen::Vector2d direction = Eigen::Vector2d::Zero();  ///< sweep: unit direction on the table
  double distance_m = 0.0;              ///< sweep: how far
  std::array<int, 2> corner = {0, 0};   ///< fold: the cloth corner pinched
  std::string fold_to = "center";       ///< fold: "center" or "opposite"
};

/// A task: its instruction and paraphrases, its success predicate, step limit, initial joint
/// positions and the expert's plan.
struct Task {
  std::string id;
  std::string scene;
  std::string set;  ///< "training", or the paper's evaluation set ("B task concatenation", ...)
  bool compositional = false;  ///< needs several primitives chained (the paper's sets B, C, D)
  std::string instruction;
  std::vector<std::string> paraphrases;  ///< at least 5
  int step_limit = 60;                   ///< control steps
  StartConditions start;  ///< joints and object start ranges that differ from the scene's
  Predicate success;
  std::vector<ExpertStep> expert;
};

/// The task file of a scene: scenes_dir()/tasks/<scene_name>.json.
std::filesystem::path tasks_file(const std::string& scene_name);

/// Whether the scene has a task file (the `empty` scene, for one, has none).
bool scene_has_tasks(const std::string& scene_name);

/// Loads tasks_file(scene.name) (or a path ending in .json) and checks every name in it
/// against the scene. Throws InputError naming the file, the task and the bad entry.
std::vector<Task> load_tasks(const Scene& scene, const std::filesystem::path& path = {});

/// The task `id` of a scene; throws InputError listing the scene's tasks if there is none.
Task find_task(const Scene& scene, const std::string& id);

/// The version of the success predicates' semantics, stored with every automatic score.
/// 1: regions as boxes, no release or rest required, sequences latched. 2: settled goals (released,
/// at rest, supported), containers by their real shape, cloth as it lies, nothing latched.
/// 3: a settled object sunk into anything (the table, a container's wall or floor) is not placed;
/// on a cloth means above its top layer and held up by it, not under it.
inline constexpr int kPredicateVersion = 3;

/// "At rest": every body of an object slower than these (m/s, rad/s). A drawer's slide, m/s.
inline constexpr double kRestLinearSpeedMps = 0.02;
inline constexpr double kRestAngularSpeedRadps = 0.5;
inline constexpr double kRestDrawerSpeedMps = 0.01;
/// A task succeeds once its goal has held, settled, for this many consecutive control steps.
inline constexpr int kSettledSteps = 3;
/// A folded cloth lies flat when no element's centre is higher above the table top (m): a layer
/// or two of cloth, not a flap held up or a heap.
inline constexpr double kClothFlatMaxHeightM = 0.04;
/// A swept or placed cloth lies on the table when at least half of its elements rest on it (their
/// centres at most kClothRestingHeightM above its top) and none is higher than
/// kClothOnTableMaxHeightM: wrinkled against something is fine, lifted or draped is not.
inline constexpr double kClothRestingHeightM = 0.02;
inline constexpr double kClothOnTableMaxHeightM = 0.08;
/// A settled rigid object reaches no deeper than this into anything (m): by the MuJoCo contact
/// distance of each of its contacts, and by its lowest point below the table top and below the
/// floor of a container it is inside (MuJoCo 2.2 reports a box-box overlap at half its depth).
/// Resting contacts sink in a fraction of a millimetre under MuJoCo, up to 2.5 mm under Bullet;
/// an object pushed into the table top or through a bowl's wall or floor, by its own size.
inline constexpr double kMaxPenetrationM = 0.004;
/// A container or surface is upright when its axis is within this angle of vertical (rad).
inline constexpr double kUprightMaxTiltRad = 0.5;

/// Where each object of a scene was when an episode started (`displaced` measures from there).
using StartPositions = std::map<std::string, Eigen::Vector3d>;
StartPositions start_positions(const World& world);

/// An object's position as predicates see it: a rigid body's centre of mass, a cloth's centroid,
/// a drawer body's origin.
Eigen::Vector3d object_centre(const World& world, const std::string& name);

/// Whether `p` holds in the world's current state, settled as Predicate says. Stateless: a
/// `sequence` nested below the root holds when its last child does (TaskMonitor keeps the
/// order of a root sequence). When it does not hold and `why_not` is given, it receives the
/// first reason found, e.g. "sushi is held by the gripper".
bool goal_holds(const Predicate& p, const World& world, const StartPositions& start,
                std::string* why_not = nullptr);

/// One sub-goal of a task and whether it is met now.
struct SubGoal {
  std::string description;
  bool met = false;
  /// When not met: why, as far as the predicate can tell ("sushi is moving"); may be empty.
  /// kDoneOutOfOrder when it holds but came about before the sub-goal ahead of it in a sequence.
  std::string why_not;
};

inline constexpr const char* kDoneOutOfOrder = "done out of order";

/// Whether a sub-goal of a sequence holds but does not count, having come about before the one
/// ahead of it (the last stage of a composite done first, say). Older recordings say so too.
inline bool done_out_of_order(const SubGoal& g) { return !g.met && g.why_not == kDoneOutOfOrder; }

/// The state of a task at one step: success, the fraction of sub-goals met, and which.
struct TaskProgress {
  bool success = false;
  double partial = 0.0;
  std::vector<SubGoal> sub_goals;
};

/// Evaluates a task's success predicate as an episode runs, one update per control step. The
/// sub-goals are the top-level children of an `all` or `sequence`, or the predicate itself; a
/// sub-goal is met when it holds now (goal_holds), and in a sequence only if its current run of
/// holding began no earlier than the step the sub-goal before it was first reached. Nothing
/// latches: partial is the fraction met now, and the task succeeds once every sub-goal has been
/// met for kSettledSteps consecutive updates. Start positions are taken from the world when the
/// monitor is built or reset.
class TaskMonitor final {
 public:
  TaskMonitor(Task task, const World& world);
  /// Forgets the episode so far and takes the world's current state as the start.
  void reset(const World& world);
  /// Evaluates the predicate on the world's current state and returns the progress.
  TaskProgress update(const World& world);
  const Task& task() const { return task_; }

 private:
  Task task_;
  StartPositions start_;
  int updates_ = 0;
  int settled_updates_ = 0;          // consecutive updates with every sub-goal met
  std::vector<int> holding_since_;   // update at which each sub-goal's run began, -1 if not held
  std::vector<int> reached_at_;      // update at which each was first reached in order, or -1
};

}  // namespace tra::sim
