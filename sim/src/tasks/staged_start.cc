#include "sim/tasks/staged_start.h"

#include <algorithm>
#include <array>
#include <map>
#include <optional>
#include <random>
#include <set>

#include "base/unit_draw.h"
#include "sim/base/error.h"

namespace tra::sim {
namespace {

using Corners = std::set<std::array<int, 2>>;

// what setting up one task's goal takes: objects moved onto targets, drawers opened, and (only
// the expert can) objects or cloths pushed along, cloth corners folded
struct GoalSetup {
  std::vector<StagedObject> objects;
  std::map<std::string, double> joints;
  std::set<std::string> moved;              // the objects and drawers it moves as a whole
  std::map<std::string, Corners> folds;     // the cloths it folds, and which of their corners
};

// the setup that meets `p`, or none when a start cannot be set up to meet it: by placing
// objects and setting joints, or with `by_expert` also by the expert doing the task
std::optional<GoalSetup> setup_for(const Predicate& p, const Scene& scene, StagedBy by) {
  GoalSetup setup;
  std::vector<const Predicate*> leaves;
  if (p.type == Predicate::Type::kAll) {
    for (const auto& c : p.children) leaves.push_back(&c);
  } else {
    leaves.push_back(&p);
  }
  for (const Predicate* leaf : leaves) {
    switch (leaf->type) {
      case Predicate::Type::kInside:
      case Predicate::Type::kOn:
      case Predicate::Type::kInArea: {
        if (scene.object(leaf->object).kind != ObjectKind::kRigid) return std::nullopt;
        StagedObject staged{leaf->object, leaf->target, std::nullopt};
        if (leaf->type == Predicate::Type::kInArea) {
          staged.area = {{leaf->area.x_m, leaf->area.y_m}};
        }
        setup.objects.push_back(std::move(staged));
        setup.moved.insert(leaf->object);
        break;
      }
      case Predicate::Type::kDrawerOpen: {
        const SceneObject& drawer = scene.object(leaf->object);
        setup.joints[drawer.drawer_joint] = drawer.drawer_travel_m;
        setup.moved.insert(leaf->object);
        break;
      }
      case Predicate::Type::kDisplaced:
        if (by != StagedBy::kExpert) return std::nullopt;
        setup.moved.insert(leaf->object);
        break;
      case Predicate::Type::kFolded:
        if (by != StagedBy::kExpert) return std::nullopt;
        setup.folds[leaf->object].insert(leaf->corners.begin(), leaf->corners.end());
        break;
      case Predicate::Type::kNot:
        break;  // "the mushroom is not in the drawer": follows from where it is put
      default:
        return std::nullopt;  // closed drawers, choices, orders
    }
  }
  if (setup.moved.empty() && setup.folds.empty()) return std::nullopt;
  return setup;
}

bool share_a_corner(const Corners& a, const Corners& b) {
  return std::any_of(a.begin(), a.end(), [&](const auto& c) { return b.count(c) > 0; });
}

// the cloths that `goal` puts something on
std::set<std::string> cloths_loaded_by(const GoalSetup& goal, const Scene& scene) {
  std::set<std::string> cloths;
  for (const auto& o : goal.objects) {
    if (!o.target.empty() && scene.object(o.target).kind == ObjectKind::kCloth) {
      cloths.insert(o.target);
    }
  }
  return cloths;
}

// What the goals taken for one start move, so that no two of them move the same thing: an
// object or drawer has one place, a cloth corner one fold. Folding corners of a cloth moves the
// cloth only there; pushing it moves all of it. A cloth that is pushed or folded drags along
// what lies on it, so no goal puts anything on a cloth another moves.
struct Claimed {
  std::set<std::string> moved;
  std::map<std::string, Corners> folds;
  std::set<std::string> loaded_cloths;

  bool clashes_with(const GoalSetup& goal, const Scene& scene) const {
    for (const auto& o : goal.moved) {
      if (moved.count(o) > 0 || folds.count(o) > 0 || loaded_cloths.count(o) > 0) return true;
    }
    for (const auto& [cloth, corners] : goal.folds) {
      if (moved.count(cloth) > 0 || loaded_cloths.count(cloth) > 0) return true;
      const auto taken = folds.find(cloth);
      if (taken != folds.end() && share_a_corner(taken->second, corners)) return true;
    }
    for (const auto& cloth : cloths_loaded_by(goal, scene)) {
      if (moved.count(cloth) > 0 || folds.count(cloth) > 0) return true;
    }
    return false;
  }
  void add(const GoalSetup& goal, const Scene& scene) {
    moved.insert(goal.moved.begin(), goal.moved.end());
    for (const auto& [cloth, corners] : goal.folds) folds[cloth].insert(corners.begin(), corners.end());
    const std::set<std::string> loaded = cloths_loaded_by(goal, scene);
    loaded_cloths.insert(loaded.begin(), loaded.end());
  }
};

// every object a predicate names, as object or as target
void collect_names(const Predicate& p, std::set<std::string>& names) {
  if (!p.object.empty()) names.insert(p.object);
  if (!p.target.empty()) names.insert(p.target);
  for (const auto& c : p.children) collect_names(c, names);
}

// everything `task` names: its success's and its expert's objects and targets, the objects its
// start places and the drawers whose joints it sets
std::set<std::string> named_by(const Task& task, const Scene& scene) {
  std::set<std::string> names;
  collect_names(task.success, names);
  for (const auto& s : task.expert) {
    names.insert(s.object);
    if (!s.target.empty()) names.insert(s.target);
  }
  for (const auto& [name, ranges] : task.start.objects) names.insert(name);
  for (const auto& o : scene.objects) {
    if (o.kind == ObjectKind::kDrawer && task.start.joints.count(o.drawer_joint) > 0) {
      names.insert(o.name);
    }
  }
  return names;
}

// the staged-start stream of a seed, apart from the World's draws from the seed itself
constexpr std::uint64_t kStagedStream = 0x5374616765645374ULL;  // "StagedSt"

void check_scene(const Scene& scene, const Task& task) {
  if (task.scene != scene.name) {
    throw InputError("task '" + task.id + "' belongs to scene '" + task.scene + "', not to '" +
                     scene.name + "'");
  }
}

}  // namespace

std::vector<const Task*> stageable_goals(const Scene& scene, const Task& task,
                                         const std::vector<Task>& scene_tasks, StagedBy by) {
  check_scene(scene, task);
  if (by == StagedBy::kExpert && !scene.staged_starts.expert_only_goals) by = StagedBy::kPlacement;
  const std::set<std::string> named = named_by(task, scene);
  std::set<std::string> moved_by_task;
  // what the task folds counts as its own cloth's corners, so another corner's fold may be staged
  std::map<std::string, Corners> folded_by_task;
  for (const auto& s : task.expert) {
    moved_by_task.insert(s.object);
    if (s.kind == ExpertStep::Kind::kFoldCorner) folded_by_task[s.object].insert(s.corner);
  }
  std::vector<const Task*> goals;
  for (const Task& other : scene_tasks) {
    if (other.id == task.id || other.compositional || other.scene != scene.name) continue;
    const std::optional<GoalSetup> setup = setup_for(other.success, scene, by);
    if (!setup) continue;
    const bool touches_task =
        std::any_of(setup->moved.begin(), setup->moved.end(),
                    [&](const std::string& o) { return named.count(o) > 0; }) ||
        std::any_of(setup->folds.begin(), setup->folds.end(), [&](const auto& fold) {
          if (named.count(fold.first) == 0) return false;
          const auto own = folded_by_task.find(fold.first);
          return own == folded_by_task.end() || share_a_corner(own->second, fold.second);
        });
    // a drawer carries what is in it, but what lies on a cloth the task sweeps or folds gets
    // dragged along or folded in
    const bool on_a_moving_cloth =
        std::any_of(setup->objects.begin(), setup->objects.end(), [&](const StagedObject& o) {
          return !o.target.empty() && scene.object(o.target).kind == ObjectKind::kCloth &&
                 moved_by_task.count(o.target) > 0;
        });
    if (!touches_task && !on_a_moving_cloth) goals.push_back(&other);
  }
  return goals;
}

EpisodeStart episode_start(const Scene& scene, const Task& task,
                           const std::vector<Task>& scene_tasks, std::uint64_t seed, bool staged,
                           StagedBy by) {
  check_scene(scene, task);
  EpisodeStart start{task.start, {}};
  if (!staged || scene.staged_starts.probability <= 0.0) return start;
  std::mt19937_64 rng(seed ^ kStagedStream);
  if (unit_draw(rng) >= scene.staged_starts.probability) return start;
  std::vector<const Task*> goals = stageable_goals(scene, task, scene_tasks, by);
  if (goals.empty()) return start;

  // how many, then which: the goals in a drawn order, each taken unless it moves something
  // one taken before it moves (an object has one place; a drawer one opening)
  const int wanted = 1 + static_cast<int>(unit_draw(rng) * scene.staged_starts.max_goals);
  for (std::size_t i = goals.size() - 1; i > 0; --i) {
    std::swap(goals[i], goals[static_cast<std::size_t>(unit_draw(rng) * static_cast<double>(i + 1))]);
  }
  Claimed claimed;
  // what is to lie on each surface or cloth (in footprint radii, m): things on a surface must
  // lie side by side on its top, so their radii may add up to its radius at most. The task's own
  // object counts; heaps in a container are fine
  std::map<std::string, double> load;
  auto holds_side_by_side = [&](const std::string& target) {
    if (target.empty()) return false;
    const ObjectKind kind = scene.object(target).kind;
    return kind == ObjectKind::kSurface || kind == ObjectKind::kCloth;
  };
  for (const auto& s : task.expert) {
    if (s.kind == ExpertStep::Kind::kPickPlace && holds_side_by_side(s.target)) {
      load[s.target] += scene.object(s.object).radius_m;
    }
  }
  for (const Task* goal : goals) {
    if (static_cast<int>(start.staged_tasks.size()) == wanted) break;
    GoalSetup setup = *setup_for(goal->success, scene, by);
    if (claimed.clashes_with(setup, scene)) continue;
    // a table area is kept clear for an object to go to: with a second area kept clear (the
    // task's own, or another goal's) the other objects may find no room left
    const bool clears_an_area =
        std::any_of(setup.objects.begin(), setup.objects.end(),
                    [](const StagedObject& o) { return o.area.has_value(); });
    if (clears_an_area && !start.conditions.keep_clear.empty()) continue;
    std::map<std::string, double> loaded = load;
    for (const auto& object : setup.objects) {
      if (holds_side_by_side(object.target)) {
        loaded[object.target] += scene.object(object.object).radius_m;
      }
    }
    if (std::any_of(loaded.begin(), loaded.end(), [&](const auto& entry) {
          return entry.second > scene.object(entry.first).radius_m;
        })) {
      continue;
    }
    load = std::move(loaded);
    claimed.add(setup, scene);
    for (auto& object : setup.objects) {
      if (object.area) start.conditions.keep_clear.push_back(*object.area);
      start.conditions.staged.push_back(std::move(object));
    }
    for (const auto& [joint, value] : setup.joints) start.conditions.joints[joint] = value;
    start.staged_tasks.push_back(goal->id);
  }
  return start;
}

EpisodeStart expert_staging_start(const Scene& scene, const Task& task,
                                  const std::vector<Task>& scene_tasks, const EpisodeStart& drawn) {
  check_scene(scene, task);
  const std::set<std::string> named = named_by(task, scene);
  auto drawer_of = [&](const std::string& joint) -> std::string {
    for (const auto& o : scene.objects) {
      if (o.kind == ObjectKind::kDrawer && o.drawer_joint == joint) return o.name;
    }
    return joint;
  };
  EpisodeStart start{task.start, {}};
  for (const auto& id : drawn.staged_tasks) {
    const auto staged = std::find_if(scene_tasks.begin(), scene_tasks.end(),
                                     [&](const Task& t) { return t.id == id; });
    if (staged == scene_tasks.end()) {
      throw InputError("staged task '" + id + "' is not a task of scene '" + scene.name + "'");
    }
    const auto& joints = staged->start.joints;
    if (std::any_of(joints.begin(), joints.end(),
                    [&](const auto& joint) { return named.count(drawer_of(joint.first)) > 0; })) {
      continue;
    }
    for (const auto& [joint, value] : joints) start.conditions.joints.emplace(joint, value);
    start.staged_tasks.push_back(id);
  }
  return start;
}

std::optional<Eigen::Vector3d> draw_arm_start(std::uint64_t seed, double probability,
                                              const ArmStartRegion& region) {
  if (!(probability >= 0.0 && probability <= 1.0)) {
    throw InputError("arm start probability must be in [0, 1], got " + std::to_string(probability));
  }
  // a stream apart from the objects' and the staged start's draws, so that these stay as they are
  std::mt19937_64 rng(seed ^ 0xa5a5'1e57'0a2d'3f11ULL);
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  if (unit(rng) >= probability) return std::nullopt;
  auto draw = [&](const Range& r) { return r.lo + (r.hi - r.lo) * unit(rng); };
  const double x = draw(region.x), y = draw(region.y);
  return Eigen::Vector3d(x, y, draw(region.z));
}

}  // namespace tra::sim
