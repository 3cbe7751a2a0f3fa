#include "sim/tasks/task.h"

#include <algorithm>
#include <sstream>

#include "base/json_util.h"
#include "scene/scene_json.h"
#include "sim/base/error.h"
#include "sim/physics/world.h"

namespace tra::sim {
namespace {

using json_util::require;
using nlohmann::json;

// the single key of a {"name": {...}} element, with its body
std::pair<std::string, json> single_entry(const json& j, const std::string& context) {
  if (!j.is_object() || j.size() != 1) {
    throw InputError(context + ": expected an object with exactly one key, got " + j.dump());
  }
  return {j.begin().key(), j.begin().value()};
}

class Parser {
 public:
  Parser(const Scene& scene, std::string context) : scene_(scene), context_(std::move(context)) {}

  const SceneObject& object(const json& body, const std::string& key, const std::string& where,
                            std::initializer_list<ObjectKind> kinds) const {
    const auto name = require<std::string>(body, key, where);
    if (!scene_.has_object(name)) {
      throw InputError(where + ": unknown object '" + name + "' (scene '" + scene_.name + "')");
    }
    const SceneObject& o = scene_.object(name);
    if (kinds.size() > 0 && std::find(kinds.begin(), kinds.end(), o.kind) == kinds.end()) {
      throw InputError(where + ": object '" + name + "' is not of a kind this entry accepts");
    }
    return o;
  }

  Area area(const json& body, const std::string& where) const {
    auto range = [&](const std::string& key) {
      const auto v = require<std::vector<double>>(body, key, where);
      if (v.size() != 2 || v[0] > v[1]) {
        throw InputError(where + ": '" + key + "' must be [lo, hi] with lo <= hi");
      }
      return Range{v[0], v[1]};
    };
    Area a{range("x"), range("y")};
    if (body.contains("z")) a.z_m = range("z");
    return a;
  }

  Eigen::Vector2d direction(const json& body, const std::string& where) const {
    const auto v = require<std::vector<double>>(body, "direction", where);
    if (v.size() != 2 || (v[0] == 0 && v[1] == 0)) {
      throw InputError(where + ": 'direction' must be a non-zero [x, y]");
    }
    return Eigen::Vector2d(v[0], v[1]).normalized();
  }

  std::array<int, 2> corner(const json& value, const SceneObject& cloth,
                            const std::string& where) const {
    std::vector<int> rc;
    try {
      rc = value.get<std::vector<int>>();
    } catch (const json::exception&) {
      throw InputError(where + ": a corner must be [row, column]");
    }
    const int last_row = cloth.cloth_count[0] - 1;
    const int last_column = cloth.cloth_count[1] - 1;
    if (rc.size() != 2 || (rc[0] != 0 && rc[0] != last_row) ||
        (rc[1] != 0 && rc[1] != last_column)) {
      throw InputError(where + ": " + value.dump() + " is not a corner of cloth '" + cloth.name +
                       "' (rows 0.." + std::to_string(last_row) + ", columns 0.." +
                       std::to_string(last_column) + ")");
    }
    return {rc[0], rc[1]};
  }

  std::string fold_to(const json& body, const std::string& where) const {
    const auto to = json_util::optional<std::string>(body, "to", "center", where);
    if (to != "center" && to != "opposite") {
      throw InputError(where + ": 'to' must be \"center\" or \"opposite\", not \"" + to + "\"");
    }
    return to;
  }

  Predicate predicate(const json& j, const std::string& where) const {
    const auto [name, body] = single_entry(j, where);
    const std::string here = where + ": " + name;
    Predicate p;
    if (name == "all" || name == "any" || name == "sequence") {
      p.type = name == "all"   ? Predicate::Type::kAll
               : name == "any" ? Predicate::Type::kAny
                               : Predicate::Type::kSequence;
      if (!body.is_array() || body.empty()) throw InputError(here + ": expected a non-empty array");
      for (std::size_t i = 0; i < body.size(); ++i) {
        p.children.push_back(predicate(body[i], here + "[" + std::to_string(i) + "]"));
      }
    } else if (name == "not") {
      p.type = Predicate::Type::kNot;
      p.children.push_back(predicate(body, here));
    } else if (name == "inside") {
      p.type = Predicate::Type::kInside;
      p.object = object(body, "object", here, {}).name;
      p.target =
          object(body, "container", here, {ObjectKind::kContainer, ObjectKind::kDrawer}).name;
    } else if (name == "on") {
      p.type = Predicate::Type::kOn;
      p.object = object(body, "object", here, {}).name;
      p.target = object(body, "surface", here, {ObjectKind::kSurface, ObjectKind::kCloth}).name;
    } else if (name == "in_area") {
      p.type = Predicate::Type::kInArea;
      p.object = object(body, "object", here, {}).name;
      p.area = area(body, here);
    } else if (name == "drawer_open") {
      p.type = Predicate::Type::kDrawerOpen;
      p.object = object(body, "drawer", here, {ObjectKind::kDrawer}).name;
      p.value = require<double>(body, "fraction", here);
    } else if (name == "drawer_closed") {
      p.type = Predicate::Type::kDrawerClosed;
      p.object = object(body, "drawer", here, {ObjectKind::kDrawer}).name;
      p.value = json_util::optional<double>(body, "tolerance_m", 0.01, here);
    } else if (name == "displaced") {
      p.type = Predicate::Type::kDisplaced;
      p.object = object(body, "object", here, {}).name;
      p.direction = direction(body, here);
      p.value = require<double>(body, "distance_m", here);
    } else if (name == "folded") {
      p.type = Predicate::Type::kFolded;
      const SceneObject& cloth = object(body, "cloth", here, {ObjectKind::kCloth});
      p.object = cloth.name;
      if (cloth.cloth_count[0] != cloth.cloth_count[1] || cloth.cloth_count[0] % 2 == 0) {
        throw InputError(here + ": cloth '" + cloth.name +
                         "' must be a square grid with an odd count to be folded (it has " +
                         std::to_string(cloth.cloth_count[0]) + " x " +
                         std::to_string(cloth.cloth_count[1]) + ")");
      }
      const auto corners = require<json>(body, "corners", here);
      if (!corners.is_array() || corners.empty()) {
        throw InputError(here + ": 'corners' must be a non-empty array of [row, column]");
      }
      for (const auto& c : corners) p.corners.push_back(corner(c, cloth, here));
      p.fold_to = fold_to(body, here);
      p.value = require<double>(body, "max_distance_m", here);
    } else {
      throw InputError(here + ": unknown predicate '" + name +
                       "' (expected inside, on, in_area, drawer_open, drawer_closed, displaced, "
                       "folded, not, any, all, sequence)");
    }
    return p;
  }

  ExpertStep expert_step(const json& j, const std::string& where) const {
    const auto [name, body] = single_entry(j, where);
    const std::string here = where + ": " + name;
    ExpertStep s;
    if (name == "pick_place") {
      s.kind = ExpertStep::Kind::kPickPlace;
      s.object = object(body, "object", here, {ObjectKind::kRigid}).name;
      if (body.contains("to_area")) {
        s.area = area(require<json>(body, "to_area", here), here + ": to_area");
      } else {
        s.target = object(body, "to", here,
                          {ObjectKind::kContainer, ObjectKind::kSurface, ObjectKind::kDrawer,
                           ObjectKind::kCloth})
                       .name;
      }
    } else if (name == "open_drawer" || name == "close_drawer") {
      s.kind =
          name == "open_drawer" ? ExpertStep::Kind::kOpenDrawer : ExpertStep::Kind::kCloseDrawer;
      s.object = object(body, "drawer", here, {ObjectKind::kDrawer}).name;
    } else if (name == "sweep") {
      s.kind = ExpertStep::Kind::kSweep;
      s.object = object(body, "cloth", here, {ObjectKind::kCloth}).name;
      s.direction = direction(body, here);
      s.distance_m = require<double>(body, "distance_m", here);
    } else if (name == "fold") {
      s.kind = ExpertStep::Kind::kFoldCorner;
      const SceneObject& cloth = object(body, "cloth", here, {ObjectKind::kCloth});
      s.object = cloth.name;
      s.corner = corner(require<json>(body, "corner", here), cloth, here);
      s.fold_to = fold_to(body, here);
    } else {
      throw InputError(here + ": unknown expert primitive '" + name +
                       "' (expected pick_place, open_drawer, close_drawer, sweep, fold)");
    }
    return s;
  }

  Task task(const json& j, std::size_t index) const {
    const std::string where = context_ + ": task " + std::to_string(index);
    Task t;
    t.id = require<std::string>(j, "id", where);
    const std::string here = context_ + ": task '" + t.id + "'";
    t.scene = scene_.name;
    t.set = require<std::string>(j, "set", here);
    t.compositional = require<bool>(j, "compositional", here);
    t.instruction = require<std::string>(j, "instruction", here);
    t.paraphrases = require<std::vector<std::string>>(j, "paraphrases", here);
    if (t.paraphrases.size() < 5) {
      throw InputError(here + ": needs at least 5 paraphrases, has " +
                       std::to_string(t.paraphrases.size()));
    }
    t.step_limit = require<int>(j, "step_limit", here);
    if (t.step_limit < 1) throw InputError(here + ": 'step_limit' must be positive");
    t.start.joints =
        json_util::optional<std::map<std::string, double>>(j, "initial_joints", {}, here);
    if (j.contains("start")) {
      const auto start = require<json>(j, "start", here);
      if (!start.is_object()) throw InputError(here + ": 'start' must map objects to ranges");
      for (const auto& [name, ranges] : start.items()) {
        const std::string entry = here + ": start: '" + name + "'";
        if (!scene_.has_object(name) || !scene_.object(name).movable()) {
          throw InputError(entry + ": not a movable object of scene '" + scene_.name + "'");
        }
        t.start.objects[name] = parse_start_ranges(ranges, entry, &scene_.object(name).start);
      }
    }
    if (j.contains("keep_clear")) {
      const auto areas = require<json>(j, "keep_clear", here);
      if (!areas.is_array()) throw InputError(here + ": 'keep_clear' must be an array of areas");
      for (std::size_t i = 0; i < areas.size(); ++i) {
        const Area a = area(areas[i], here + ": keep_clear[" + std::to_string(i) + "]");
        t.start.keep_clear.push_back({a.x_m, a.y_m});
      }
    }
    t.success = predicate(require<json>(j, "success", here), here + ": success");
    const auto expert = require<json>(j, "expert", here);
    if (!expert.is_array() || expert.empty()) {
      throw InputError(here + ": 'expert' must be a non-empty array of primitives");
    }
    for (std::size_t i = 0; i < expert.size(); ++i) {
      t.expert.push_back(expert_step(expert[i], here + ": expert[" + std::to_string(i) + "]"));
    }
    return t;
  }

 private:
  const Scene& scene_;
  std::string context_;
};

std::string format_area(const Area& a) {
  std::ostringstream s;
  s << "x " << a.x_m.lo << ".." << a.x_m.hi << ", y " << a.y_m.lo << ".." << a.y_m.hi;
  return s.str();
}

}  // namespace

std::string Predicate::describe() const {
  std::ostringstream s;
  auto join = [&](const char* separator) {
    for (std::size_t i = 0; i < children.size(); ++i) {
      s << (i ? separator : "") << children[i].describe();
    }
  };
  switch (type) {
    case Type::kInside:
      s << object << " inside " << target;
      break;
    case Type::kOn:
      s << object << " on " << target;
      break;
    case Type::kInArea:
      s << object << " in area (" << format_area(area) << ")";
      break;
    case Type::kDrawerOpen:
      s << object << " open >= " << value * 100 << "%";
      break;
    case Type::kDrawerClosed:
      s << object << " closed";
      break;
    case Type::kDisplaced:
      s << object << " moved " << value << " m towards (" << direction.x() << ", " << direction.y()
        << ")";
      break;
    case Type::kFolded:
      s << object << " corner" << (corners.size() > 1 ? "s" : "");
      for (const auto& c : corners) s << " (" << c[0] << "," << c[1] << ")";
      s << " folded to the " << fold_to;
      break;
    case Type::kNot:
      s << "not (" << children[0].describe() << ")";
      break;
    case Type::kAny:
      s << "either ";
      join(" or ");
      break;
    case Type::kAll:
      join(" and ");
      break;
    case Type::kSequence:
      join(", then ");
      break;
  }
  return s.str();
}

std::filesystem::path tasks_file(const std::string& scene_name) {
  return scenes_dir() / "tasks" / (scene_name + ".json");
}

bool scene_has_tasks(const std::string& scene_name) {
  return std::filesystem::exists(tasks_file(scene_name));
}

std::vector<Task> load_tasks(const Scene& scene, const std::filesystem::path& path_override) {
  const std::filesystem::path path =
      path_override.empty() ? tasks_file(scene.name) : path_override;
  const json j = json_util::read_file(path, "tasks");
  const std::string context = "tasks '" + path.string() + "'";
  const auto scene_name = require<std::string>(j, "scene", context);
  if (scene_name != scene.name) {
    throw InputError(context + ": written for scene '" + scene_name + "', not '" + scene.name +
                     "'");
  }
  const auto tasks = require<json>(j, "tasks", context);
  if (!tasks.is_array()) throw InputError(context + ": 'tasks' must be an array");
  Parser parser(scene, context);
  std::vector<Task> result;
  for (std::size_t i = 0; i < tasks.size(); ++i) {
    Task t = parser.task(tasks[i], i);
    if (std::any_of(result.begin(), result.end(), [&](const Task& o) { return o.id == t.id; })) {
      throw InputError(context + ": task id '" + t.id + "' is used twice");
    }
    result.push_back(std::move(t));
  }
  return result;
}

Task find_task(const Scene& scene, const std::string& id) {
  std::string known;
  for (auto& t : load_tasks(scene)) {
    if (t.id == id) return t;
    known += (known.empty() ? "" : ", ") + t.id;
  }
  throw InputError("scene '" + scene.name + "': unknown task '" + id + "' (tasks: " + known + ")");
}

TaskMonitor::TaskMonitor(Task task, const World& world) : task_(std::move(task)) {
  if (task_.scene != world.scene().name) {
    throw InputError("task '" + task_.id + "' belongs to scene '" + task_.scene + "', not to '" +
                     world.scene().name + "'");
  }
  reset(world);
}

void TaskMonitor::reset(const World& world) {
  start_ = start_positions(world);
  const bool grouped = task_.success.type == Predicate::Type::kAll ||
                       task_.success.type == Predicate::Type::kSequence;
  const std::size_t count = grouped ? task_.success.children.size() : 1;
  updates_ = 0;
  settled_updates_ = 0;
  holding_since_.assign(count, -1);
  reached_at_.assign(count, -1);
}

TaskProgress TaskMonitor::update(const World& world) {
  const Predicate& root = task_.success;
  const bool grouped = root.type == Predicate::Type::kAll || root.type == Predicate::Type::kSequence;
  const bool ordered = root.type == Predicate::Type::kSequence;
  const int now = updates_++;
  TaskProgress progress;
  for (std::size_t i = 0; i < holding_since_.size(); ++i) {
    const Predicate& goal = grouped ? root.children[i] : root;
    std::string why_not;
    const bool holds = goal_holds(goal, world, start_, &why_not);
    if (!holds) {
      holding_since_[i] = -1;
    } else if (holding_since_[i] < 0) {
      holding_since_[i] = now;
    }
    // in a sequence, a sub-goal counts only if it came about after the one before was reached
    bool met = holds;
    if (ordered && i > 0) met = met && reached_at_[i - 1] >= 0 && holding_since_[i] >= reached_at_[i - 1];
    if (met && reached_at_[i] < 0) reached_at_[i] = now;
    if (holds && !met) why_not = kDoneOutOfOrder;
    progress.sub_goals.push_back({goal.describe(), met, met ? "" : why_not});
  }
  const auto met = std::count_if(progress.sub_goals.begin(), progress.sub_goals.end(),
                                 [](const SubGoal& g) { return g.met; });
  const bool all_met = met == static_cast<long>(progress.sub_goals.size());
  settled_updates_ = all_met ? settled_updates_ + 1 : 0;
  progress.partial = static_cast<double>(met) / static_cast<double>(progress.sub_goals.size());
  progress.success = settled_updates_ >= kSettledSteps;
  return progress;
}

}  // namespace tra::sim
