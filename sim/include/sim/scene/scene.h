#pragma once

#include <array>
#include <filesystem>
#include <optional>
#include <string>
#include <vector>

namespace tra::sim {

/// What an object in a scene is, which decides how it is randomised and which predicates apply.
enum class ObjectKind {
  kRigid,      ///< a free body that can be grasped (has a `NAME_grasp` site)
  kContainer,  ///< a free body with an inside (`NAME_region` site): bowl, pot
  kSurface,    ///< a free body things go on (`NAME_region` site): plate
  kCloth,      ///< a MuJoCo cloth or 2D grid composite with bodies `NAMEB<i>_<j>`
  kDrawer,     ///< a sliding drawer: a slide joint, 0 = closed, opening towards the robot
};

/// A closed interval [lo, hi].
struct Range {
  double lo = 0.0;
  double hi = 0.0;
};

/// The ranges a movable object's start pose is drawn from, uniformly.
struct StartRanges {
  Range x_m, y_m;    ///< start position (world frame, or relative: see SceneObject::on / in)
  Range yaw_rad;     ///< rotation about world z
};

/// One object of a scene manifest, with the ranges its start pose is drawn from.
struct SceneObject {
  std::string name;
  ObjectKind kind = ObjectKind::kRigid;
  double radius_m = 0.0;         ///< footprint radius used to keep sampled starts apart
  /// How many ways round a rigid object can be pinched the same: 2 for most (either side), 4
  /// for square ones (any quarter turn), 0 for round ones (any yaw at all).
  int grasp_symmetry = 2;
  StartRanges start;
  /// Resting on another object: the start ranges are world positions with that object at its
  /// MJCF pose, and its sampled displacement from there is added.
  std::optional<std::string> on;
  /// Inside a drawer: the start ranges are offsets from the drawer body where it starts.
  std::optional<std::string> in;
  std::array<int, 2> cloth_count = {0, 0};  ///< grid size of a cloth
  std::string drawer_joint;      ///< slide joint of a drawer
  double drawer_travel_m = 0.0;  ///< how far a drawer opens

  bool movable() const { return kind != ObjectKind::kDrawer; }
};

/// A scene manifest's `staged_starts`: how a staged start (sim/staged_start.h), when a caller
/// asks for one, is drawn. A staged start has other objects already where the scene's other
/// single-step tasks leave them (the corn on the plate while the sushi goes into the bowl), as
/// Bridge's cluttered, half-done scenes have, so that single-step demos cover the stages a
/// composed task passes through.
struct StagedStarts {
  double probability = 0.0;  ///< that a seed's start is staged, in [0, 1]; 0: never
  int max_goals = 1;         ///< other tasks' goals set up at most in one start, >= 1
  /// Whether a start staged by the expert also sets up goals that only the expert can meet
  /// (a cloth pushed along, its corners folded); a placed start never does.
  bool expert_only_goals = false;
};

/// A scene manifest (scenes/NAME.json): the MJCF file and the objects and their start ranges.
struct Scene {
  std::string name;
  std::string description;
  std::filesystem::path manifest_path;
  std::filesystem::path mjcf_path;
  std::vector<SceneObject> objects;
  /// From the manifest's optional `"staged_starts": {"probability": p, "max_goals": n,
  /// "expert_only_goals": b}`; probability 0 when it has none.
  StagedStarts staged_starts;

  /// The object called `name`; throws InputError naming the scene and the object if absent.
  const SceneObject& object(const std::string& name) const;
  /// Whether the scene has an object called `name`.
  bool has_object(const std::string& name) const;
};

/// The folder scenes are read from: $TRA_SCENES if set, else the source tree's scenes/.
std::filesystem::path scenes_dir();

/// Loads a scene manifest by name ("drawer") or by path ("path/to/x.json"). Throws InputError
/// naming the file and what is wrong with it (missing, bad JSON, missing or ill-typed key).
Scene load_scene(const std::string& name_or_path);

/// The names of the scenes that have a manifest in scenes_dir(), sorted.
std::vector<std::string> list_scenes();

}  // namespace tra::sim
