#pragma once

// Staged starts: an episode of one single-step task that starts with other objects already where
// the scene's other single-step tasks leave them (the corn on the plate while the task is to put
// the sushi in the bowl, the mushroom in the drawer that is to be closed), as Bridge's cluttered,
// half-done scenes are, so that single-step demos cover the stages a composed task passes
// through. The demos themselves stay single-step. A scene opts in with its manifest's
// `staged_starts` (Scene::staged_starts); a caller asks for it per episode
// (EpisodeOptions::staged_start, or episode_start() before World::reset).

#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "sim/physics/world.h"
#include "sim/tasks/task.h"

namespace tra::sim {

/// Who sets a staged start's goals up: the start, by placing objects and setting joints, or the
/// scripted expert, by doing the goals' tasks (EpisodeOptions::staged_by_expert).
enum class StagedBy { kPlacement, kExpert };

/// The goals of the scene's other tasks that a staged start of `task` may set up, as pointers
/// into `scene_tasks`, in their order. A task qualifies when it is single-step (not
/// compositional), its success is a leaf or an `all` of leaves that a start can be set up to meet
/// (inside, on, in_area: the object put there; drawer_open: the drawer opened all the way;
/// `not` leaves are taken to follow; and, set up by the expert in a scene whose staged_starts
/// ask for expert_only_goals, displaced: the object pushed along, and folded: the corners folded),
/// and what it moves (those leaves' objects) is nothing that `task` names: no object or target of
/// its success or its expert plan, no object its start ranges place and no joint its start sets;
/// nor does it put anything on a cloth that `task` sweeps or folds (a drawer `task` opens or
/// closes may have something in it). A fold moves its cloth only at the corners it folds, so
/// another corner's fold of the cloth that `task` folds qualifies. What `task` moves can thus
/// never start at its goal. Throws InputError if `task` is not a task of `scene`.
std::vector<const Task*> stageable_goals(const Scene& scene, const Task& task,
                                         const std::vector<Task>& scene_tasks,
                                         StagedBy by = StagedBy::kPlacement);

/// The start of one episode and which tasks' goals it sets up.
struct EpisodeStart {
  StartConditions conditions;
  /// Ids of the tasks (from stageable_goals) whose goals the start sets up; empty when the
  /// start is an ordinary one.
  std::vector<std::string> staged_tasks;
};

/// The start of an episode of `task` from `seed` in `scene`: task.start and, when `staged` is
/// set and the scene's staged_starts.probability comes up for the seed, the goals of up to
/// staged_starts.max_goals (how many is drawn) of stageable_goals() set up. They are taken in a
/// drawn order, each unless it moves something one taken before moves, or puts more on a surface
/// or cloth than lies there side by side (the footprint radii of what is put on it, the task's
/// own object included, may add up to its radius at most; a heap in a container is fine), or
/// puts an object in a table area when the start keeps an area clear already. Their objects are
/// put in or on their targets (StartConditions::staged; a table area one goes to is kept clear of
/// the other objects' draws), their drawers opened (StartConditions::joints); goals only the
/// expert can set up (`by` kExpert) are drawn too and leave the conditions as they are, for the
/// expert to meet (expert_staging_start), and two goals never push the same thing or fold the
/// same corner. When no goal is taken the start is task.start exactly. A function of the
/// arguments alone, drawn on a random stream of its own: the same seed gives the same start.
/// Throws InputError if `task` is not one of the scene's tasks.
EpisodeStart episode_start(const Scene& scene, const Task& task,
                           const std::vector<Task>& scene_tasks, std::uint64_t seed, bool staged,
                           StagedBy by = StagedBy::kPlacement);

/// The start from which the scripted expert sets up `drawn`'s staged goals by doing their tasks
/// (EpisodeOptions::staged_by_expert), rather than by placing their objects: task.start, with
/// the joints that the staged tasks' own starts set (the open drawer that the mushroom is taken
/// out of), and those staged tasks. A staged task whose start sets a joint of a drawer that `task`
/// names is dropped: the expert could not set it up without opening that drawer, which `task`
/// itself is to open or close. With none left it is an ordinary start, task.start exactly.
/// Throws InputError if `task` is not one of the scene's tasks.
EpisodeStart expert_staging_start(const Scene& scene, const Task& task,
                                  const std::vector<Task>& scene_tasks, const EpisodeStart& drawn);

/// Where an arm start may put the end-effector (world frame, m): over the middle of the table
/// that the arm reaches pointing down, from 5 to 20 cm above the table top.
struct ArmStartRegion {
  Range x{0.15, 0.40}, y{-0.18, 0.24}, z{-0.03, 0.12};
};

/// An arm start, as the end of another task's demonstration leaves the arm (the expert retreats
/// to above where it put something down): with probability `probability`, drawn for `seed` on
/// a random stream of its own, a point drawn uniformly in `region`; otherwise none (home).
std::optional<Eigen::Vector3d> draw_arm_start(std::uint64_t seed, double probability,
                                              const ArmStartRegion& region = {});

}  // namespace tra::sim
