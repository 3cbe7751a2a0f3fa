#pragma once

#include <cstdint>
#include <filesystem>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include <nlohmann/json.hpp>

#include "eval/suite.h"
#include "policies/remote_policy.h"
#include "policy/checkpoint.h"
#include "policy/policy.h"
#include "sim/physics/world.h"

namespace tra::station::eval {

/// The seeds an evaluation uses unless told otherwise: 1000 and up, which no training set of
/// this project records from (`station demos` starts at 0, its noised sets far above).
inline constexpr std::uint64_t kDefaultFirstSeed = 1000;
inline constexpr int kDefaultSeeds = 20;

/// What `station eval` was asked to run; stored with the run so that --resume makes the same plan.
struct EvalRequest {
  /// Names the run and begins every episode id it records, e.g. "eval20261218T042233".
  std::string run_id;
  std::vector<std::string> suite;  ///< names for resolve_suite
  std::vector<std::filesystem::path> checkpoints;
  /// Policies served elsewhere (`--remote-policy`, parse_remote_policy's form), evaluated beside
  /// the checkpoints on every scene of the suite.
  std::vector<std::string> remote_policies;
  std::vector<std::string> conditionings = {"language", "goal"};
  std::uint64_t first_seed = kDefaultFirstSeed;
  int seeds = kDefaultSeeds;  ///< per task, method and conditioning
  /// "task" (each task's own instruction), "paraphrases" (its paraphrases in turn, seed by
  /// seed) or the path of a TSV file of task id (or SCENE:TASK) and instruction, one per line;
  /// several lines for a task are used in turn, and a task the file does not name keeps its own.
  std::string instructions = "task";
  /// "" (the default: a goal is the scripted expert's end state, rendered for a pixels
  /// checkpoint) or the path of a TSV file of task id (or SCENE:TASK) and goal image, one per
  /// line (paths relative to the file's folder; several lines for a task are used in turn,
  /// seed by seed): a researcher's own over_shoulder pictures at the pixels checkpoints' frame
  /// size, shown with the proprio of the expert's end state. A state checkpoint cannot take
  /// them.
  std::string goal_images;
  /// "state" or "pixels": every checkpoint must be of that observation mode; empty: any.
  std::string mode;
  /// `station eval --shard I/N`: the run does the plan's groups g with g % N == I. The plan
  /// stays whole, so that every shard numbers its episodes as the unsharded run does and the
  /// shards' rows merge into its table; 0 of 1 is the whole plan.
  int shard = 0;
  int shards = 1;
  /// The engine every episode (and every expert goal) is simulated with.
  sim::Physics physics = sim::Physics::kMuJoCo;
  /// How the checkpoints read their instructions (WordNet, chaining); plain in runs recorded
  /// before it was stored.
  policy::InferenceOptions inference;
};

/// Whether the request's shard runs `group` of its plan.
inline bool in_shard(const EvalRequest& request, int group) {
  return group % request.shards == request.shard;
}

/// Parses a seed range "A-B" (A <= B, at most 100000 seeds) into the first seed and how many;
/// throws std::invalid_argument beginning with `what` otherwise.
std::pair<std::uint64_t, int> parse_seeds(const std::string& text, const std::string& what = "--seeds");

/// Parses "I/N" (0 <= I < N <= 100000); throws std::invalid_argument naming --shard otherwise.
std::pair<int, int> parse_shard(const std::string& text);

/// One policy of an evaluation, a checkpoint or a remote server, and the method its episodes
/// are counted under.
struct EvalArm {
  std::filesystem::path checkpoint;  ///< empty for a remote policy
  /// The checkpoint's metadata; of a remote policy only `id` (its name) is set.
  policy::CheckpointInfo info;
  /// The method's name ("tra", "gcbc", ...), "-pixels" appended for a pixels checkpoint,
  /// "remote:NAME" for a remote policy. Checkpoints of one method (several scenes, several
  /// training seeds) pool their episodes.
  std::string method;
  std::optional<RemotePolicyOptions> remote;

  /// A checkpoint runs the tasks of the scene it was trained on, a remote policy every task.
  bool runs_scene(const std::string& scene) const { return remote || info.scene == scene; }
  /// Whether it takes "language" or "goal" conditioning (an OpenVLA server language only;
  /// Octo and openpi servers both).
  bool takes(const std::string& conditioning) const;
  /// Whether it sees pixels (a remote policy always does), and their side.
  bool sees_pixels() const;
  int frame_size() const { return remote ? remote->image_size : info.frame_size; }
};

/// One episode to run.
struct PlannedEpisode {
  int index = 0;  ///< its place in the plan
  /// Episodes of one task and seed form a group, run by one worker, which computes the goal
  /// state once for all of them.
  int group = 0;
  SuiteTask task;
  int arm = 0;  ///< into EvalPlan::arms
  std::string conditioning;
  std::uint64_t seed = 0;
  /// What a language-conditioned policy is told; for goal conditioning it labels the episode.
  std::string instruction;
  /// Goal conditioning from a researcher's image (EvalRequest::goal_images); empty: the
  /// expert's end state.
  std::filesystem::path goal_image;
};

/// Every episode of a request, in a fixed order: task by task (the suite's order), seed by
/// seed, conditioning, then checkpoint. The same request and checkpoints always give the same
/// plan, so workers, shards and resumed runs agree on what each index means.
struct EvalPlan {
  EvalRequest request;
  std::vector<SuiteTask> tasks;
  std::vector<EvalArm> arms;
  std::vector<PlannedEpisode> episodes;
  int groups = 0;
};

/// Makes the plan: each checkpoint runs the suite's tasks of the scene it was trained on, with
/// every requested conditioning its method takes. Throws sim::InputError or
/// std::invalid_argument naming what is wrong: an unknown suite or task, no checkpoint, one
/// that does not load its metadata, one of a scene no task of the suite is in, of another mode
/// than `mode`, or a conditioning asked for alone that its method does not take; seeds < 1; a
/// shard out of range or with no group of the plan to run; an
/// instructions or goal images file that cannot be read, has a line without a tab, or names a
/// task that the suite does not have; a goal image that does not exist, cannot be decoded, is
/// not of a pixels checkpoint's frame size or is meant for a state checkpoint; a plan without
/// episodes.
EvalPlan make_plan(const EvalRequest& request);

/// The request as stored in a run's folder, and back (throws std::invalid_argument naming the
/// field that is missing or wrong).
nlohmann::json request_json(const EvalRequest& request);
EvalRequest request_from_json(const nlohmann::json& j);

}  // namespace tra::station::eval
