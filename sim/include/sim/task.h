#pragma once

#include <array>
#include <filesystem>
#include <map>
#include <optional>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "sim/scene.h"
#include "sim/world.h"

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

/// A success predicate over simulator state, as written in a task file.
struct Predicate {
  enum class Type {
    kInside,        ///< object's centre inside `target`'s region (container or drawer)
    kOn,            ///< object's centre on `target` (surface region, or a cloth's extent)
    kInArea,        ///< object's centre over `area` of the table
    kDrawerOpen,    ///< drawer `object` open by at least `value` x its travel
    kDrawerClosed,  ///< drawer `object` open by at most `value` m
    kDisplaced,     ///< object moved at least `value` m along `direction` since the start
    kFolded,        ///< each of `corners` of cloth `object` within `value` m of `fold_to`
    kNot,
    kAny,       ///< at least one child holds
    kAll,       ///< every child holds at the same time
    kSequence,  ///< the children held in this order (each counted once, after the previous)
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

/// One sub-goal of a task and whether it is met now.
struct SubGoal {
  std::string description;
  bool met = false;
};

/// The state of a task at one step: success, the fraction of sub-goals met, and which.
struct TaskProgress {
  bool success = false;
  double partial = 0.0;
  std::vector<SubGoal> sub_goals;
};

/// Evaluates a task's success predicate as an episode runs. The sub-goals are the top-level
/// children of an `all` or `sequence`, or the predicate itself. Start poses (for `displaced` and
/// `folded`) are taken from the world when the monitor is built or reset.
class TaskMonitor final {
 public:
  TaskMonitor(Task task, const World& world);
  /// Forgets the episode so far and takes the world's current state as the start.
  void reset(const World& world);
  /// Evaluates the predicate on the world's current state and returns the progress.
  TaskProgress update(const World& world);
  const Task& task() const { return task_; }

 private:
  bool holds(const Predicate& p, const World& world) const;

  Task task_;
  std::map<std::string, Eigen::Vector3d> start_positions_;
  std::vector<bool> latched_;
};

}  // namespace tra::sim
