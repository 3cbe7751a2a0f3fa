#include "sim/staged_start.h"

#include <algorithm>
#include <map>
#include <optional>
#include <random>
#include <set>

#include "sim/error.h"
#include "unit_draw.h"

namespace tra::sim {
namespace {

// what setting up one task's goal takes: objects moved onto targets, drawers opened
struct GoalSetup {
  std::vector<StagedObject> objects;
  std::map<std::string, double> joints;
  std::set<std::string> moved;  // the objects and drawers it moves
};

// the setup that meets `p`, or none when a start cannot be set up to meet it
std::optional<GoalSetup> setup_for(const Predicate& p, const Scene& scene) {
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
      case Predicate::Type::kNot:
        break;  // "the mushroom is not in the drawer": follows from where it is put
      default:
        return std::nullopt;  // closed drawers, displacements, folds, choices, orders
    }
  }
  if (setup.moved.empty()) return std::nullopt;
  return setup;
}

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
                                         const std::vector<Task>& scene_tasks) {
  check_scene(scene, task);
  const std::set<std::string> named = named_by(task, scene);
  std::set<std::string> moved_by_task;
  for (const auto& s : task.expert) moved_by_task.insert(s.object);
  std::vector<const Task*> goals;
  for (const Task& other : scene_tasks) {
    if (other.id == task.id || other.compositional || other.scene != scene.name) continue;
    const std::optional<GoalSetup> setup = setup_for(other.success, scene);
    if (!setup) continue;
    const bool touches_task = std::any_of(setup->moved.begin(), setup->moved.end(),
                                          [&](const std::string& o) { return named.count(o) > 0; });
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
                           const std::vector<Task>& scene_tasks, std::uint64_t seed, bool staged) {
  check_scene(scene, task);
  EpisodeStart start{task.start, {}};
  if (!staged || scene.staged_starts.probability <= 0.0) return start;
  std::mt19937_64 rng(seed ^ kStagedStream);
  if (unit_draw(rng) >= scene.staged_starts.probability) return start;
  std::vector<const Task*> goals = stageable_goals(scene, task, scene_tasks);
  if (goals.empty()) return start;

  // how many, then which: the goals in a drawn order, each taken unless it moves something
  // one taken before it moves (an object has one place; a drawer one opening)
  const int wanted = 1 + static_cast<int>(unit_draw(rng) * scene.staged_starts.max_goals);
  for (std::size_t i = goals.size() - 1; i > 0; --i) {
    std::swap(goals[i], goals[static_cast<std::size_t>(unit_draw(rng) * static_cast<double>(i + 1))]);
  }
  std::set<std::string> moved;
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
    GoalSetup setup = *setup_for(goal->success, scene);
    if (std::any_of(setup.moved.begin(), setup.moved.end(),
                    [&](const std::string& o) { return moved.count(o) > 0; })) {
      continue;
    }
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
    moved.insert(setup.moved.begin(), setup.moved.end());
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
