#include "sim/scene/scene.h"

#include <algorithm>
#include <cstdlib>

#include "base/json_util.h"
#include "scene_json.h"
#include "sim/base/error.h"

namespace tra::sim {
namespace {

ObjectKind parse_kind(const std::string& kind, const std::string& context) {
  if (kind == "rigid") return ObjectKind::kRigid;
  if (kind == "container") return ObjectKind::kContainer;
  if (kind == "surface") return ObjectKind::kSurface;
  if (kind == "cloth") return ObjectKind::kCloth;
  if (kind == "drawer") return ObjectKind::kDrawer;
  throw InputError(context + ": unknown kind '" + kind +
                   "' (expected rigid, container, surface, cloth or drawer)");
}

Range parse_range(const nlohmann::json& start, const std::string& key, const std::string& context) {
  const auto values = json_util::require<std::vector<double>>(start, key, context);
  if (values.size() != 2 || values[0] > values[1]) {
    throw InputError(context + ": '" + key + "' must be [lo, hi] with lo <= hi");
  }
  return {values[0], values[1]};
}

}  // namespace

StartRanges parse_start_ranges(const nlohmann::json& start, const std::string& context,
                               const StartRanges* fallback) {
  if (!start.is_object()) throw InputError(context + ": expected an object with x, y, yaw");
  for (const auto& [key, value] : start.items()) {
    if (key != "x" && key != "y" && key != "yaw") {
      throw InputError(context + ": unknown key '" + key + "' (expected x, y, yaw)");
    }
  }
  auto range = [&](const char* key, const Range* otherwise) {
    if (otherwise != nullptr && !start.contains(key)) return *otherwise;
    return parse_range(start, key, context);
  };
  return {range("x", fallback ? &fallback->x_m : nullptr),
          range("y", fallback ? &fallback->y_m : nullptr),
          range("yaw", fallback ? &fallback->yaw_rad : nullptr)};
}

namespace {

SceneObject parse_object(const nlohmann::json& j, const std::string& scene_context) {
  SceneObject object;
  object.name = json_util::require<std::string>(j, "name", scene_context + ": object");
  const std::string context = scene_context + ": object '" + object.name + "'";
  object.kind = parse_kind(json_util::require<std::string>(j, "kind", context), context);
  if (object.kind == ObjectKind::kDrawer) {
    object.drawer_joint = json_util::require<std::string>(j, "joint", context);
    object.drawer_travel_m = json_util::require<double>(j, "travel_m", context);
    return object;
  }
  object.radius_m = json_util::require<double>(j, "radius_m", context);
  object.grasp_symmetry = json_util::optional<int>(j, "grasp_symmetry", 2, context);
  if (object.grasp_symmetry != 0 && object.grasp_symmetry != 2 && object.grasp_symmetry != 4) {
    throw InputError(context + ": 'grasp_symmetry' must be 0 (round), 2 or 4");
  }
  const auto start = json_util::require<nlohmann::json>(j, "start", context);
  object.start = parse_start_ranges(start, context + ": start", nullptr);
  if (j.contains("on")) object.on = json_util::require<std::string>(j, "on", context);
  if (j.contains("in")) object.in = json_util::require<std::string>(j, "in", context);
  if (object.kind == ObjectKind::kCloth) {
    const auto count = json_util::require<std::vector<int>>(j, "count", context);
    if (count.size() != 2 || count[0] < 2 || count[1] < 2) {
      throw InputError(context + ": 'count' must be [rows, columns], each >= 2");
    }
    object.cloth_count = {count[0], count[1]};
  }
  return object;
}

StagedStarts parse_staged_starts(const nlohmann::json& j, const std::string& scene_context) {
  const std::string context = scene_context + ": staged_starts";
  if (!j.is_object()) {
    throw InputError(context + ": expected an object with probability, max_goals, expert_only_goals");
  }
  for (const auto& [key, value] : j.items()) {
    if (key != "probability" && key != "max_goals" && key != "expert_only_goals") {
      throw InputError(context + ": unknown key '" + key +
                       "' (expected probability, max_goals, expert_only_goals)");
    }
  }
  StagedStarts staged;
  staged.probability = json_util::require<double>(j, "probability", context);
  if (!(staged.probability >= 0.0 && staged.probability <= 1.0)) {
    throw InputError(context + ": 'probability' must be in [0, 1]");
  }
  staged.max_goals = json_util::optional<int>(j, "max_goals", 1, context);
  if (staged.max_goals < 1) throw InputError(context + ": 'max_goals' must be at least 1");
  staged.expert_only_goals = json_util::optional<bool>(j, "expert_only_goals", false, context);
  return staged;
}

}  // namespace

const SceneObject& Scene::object(const std::string& object_name) const {
  for (const auto& o : objects) {
    if (o.name == object_name) return o;
  }
  throw InputError("scene '" + name + "': unknown object '" + object_name + "'");
}

bool Scene::has_object(const std::string& object_name) const {
  return std::any_of(objects.begin(), objects.end(),
                     [&](const SceneObject& o) { return o.name == object_name; });
}

std::filesystem::path scenes_dir() {
  if (const char* env = std::getenv("TRA_SCENES"); env != nullptr && *env != '\0') return env;
  return TRA_SCENES_DIR;
}

Scene load_scene(const std::string& name_or_path) {
  std::filesystem::path path = name_or_path;
  if (path.extension() != ".json") path = scenes_dir() / (name_or_path + ".json");
  if (!std::filesystem::exists(path)) {
    throw InputError("scene '" + name_or_path + "': no manifest at '" + path.string() + "'");
  }
  const auto j = json_util::read_file(path, "scene");
  const std::string context = "scene '" + path.string() + "'";

  Scene scene;
  scene.manifest_path = path;
  scene.name = json_util::require<std::string>(j, "name", context);
  scene.description = json_util::optional<std::string>(j, "description", "", context);
  scene.mjcf_path = path.parent_path() / json_util::require<std::string>(j, "mjcf", context);
  if (!std::filesystem::exists(scene.mjcf_path)) {
    throw InputError(context + ": MJCF file '" + scene.mjcf_path.string() + "' does not exist");
  }
  if (j.contains("staged_starts")) {
    scene.staged_starts = parse_staged_starts(j["staged_starts"], context);
  }
  const auto objects = json_util::require<nlohmann::json>(j, "objects", context);
  if (!objects.is_array()) throw InputError(context + ": 'objects' must be an array");
  for (const auto& o : objects) {
    SceneObject object = parse_object(o, context);
    if (scene.has_object(object.name)) {
      throw InputError(context + ": object '" + object.name + "' is declared twice");
    }
    scene.objects.push_back(std::move(object));
  }
  for (const auto& o : scene.objects) {
    for (const auto& parent : {o.on, o.in}) {
      if (parent && !scene.has_object(*parent)) {
        throw InputError(context + ": object '" + o.name + "' refers to unknown object '" +
                         *parent + "'");
      }
    }
    if (o.in && scene.object(*o.in).kind != ObjectKind::kDrawer) {
      throw InputError(context + ": object '" + o.name + "': 'in' must name a drawer");
    }
  }
  return scene;
}

std::vector<std::string> list_scenes() {
  std::vector<std::string> names;
  for (const auto& entry : std::filesystem::directory_iterator(scenes_dir())) {
    if (entry.path().extension() == ".json") names.push_back(entry.path().stem().string());
  }
  std::sort(names.begin(), names.end());
  return names;
}

}  // namespace tra::sim
