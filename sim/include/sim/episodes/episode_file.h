#pragma once

#include <chrono>
#include <cstdint>
#include <filesystem>
#include <memory>
#include <map>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "sim/episodes/episode.h"
#include "sim/render/image.h"

namespace tra::sim {

/// The file format written by write_episode_file, stored in the file's `format` attribute.
inline constexpr std::string_view kEpisodeFormat = "tra-episode/1";

/// Everything about a recorded episode except its per-step arrays: what the index holds and
/// what read_episode_summary() returns without reading the trajectory.
struct EpisodeSummary {
  /// The episode's id and its file's stem: 1 to 64 characters of [A-Za-z0-9_-].
  std::string id;
  std::string scene, task, instruction;
  /// Who acted: "teleop", "expert" or "policy:<name>".
  std::string driver;
  /// The policy checkpoint's id; empty when no policy drove the episode.
  std::string checkpoint;
  /// What the policy was conditioned on: "language" (an instruction) or "goal" (a goal image)
  /// for a policy episode, empty otherwise. Files recorded before the attribute existed read
  /// back as empty.
  std::string conditioning;
  /// Why it was recorded: "demo" (teleop demonstration), "eval" (a policy or expert episode).
  std::string kind;
  /// The `station eval` run that recorded it (its run id, a valid episode id); empty for any
  /// other episode and for files recorded before the attribute existed.
  std::string suite_run;
  /// A policy's chained plan of a composite instruction, as JSON (its clauses and every switch
  /// between them with its step and reason); empty when the instruction was carried out whole,
  /// and in files recorded before plans were.
  std::string plan;
  std::uint64_t seed = 0;
  /// UTC start time, ISO 8601 with milliseconds: "2026-12-13T06:15:00.123Z".
  std::string started_at;
  /// Wall-clock duration of the episode, seconds.
  double wall_s = 0.0;
  int steps = 0;
  /// The automatic score at the end of the episode.
  TaskProgress progress;
  /// False for an episode run without an automatic score: its sentence was no task's
  /// instruction and the operator chose to run it unscored, so `progress` is empty (no
  /// sub-goals, no success) and only a human score judges it. Files without the attribute
  /// read back as scored.
  bool scored = true;
  /// Which semantics of the success predicates gave `progress` (sim::kPredicateVersion for an
  /// episode scored now; files without the attribute were scored by version 1).
  int predicate_version = kPredicateVersion;
  /// When `progress` is a later rescore (station rescore), the score recorded with the episode;
  /// the file itself always keeps that one.
  struct RecordedScore {
    int predicate_version = 1;
    TaskProgress progress;
  };
  std::optional<RecordedScore> recorded_score;
  /// A SimulationError that ended the episode early.
  std::optional<std::string> error;
  /// Whether a goal image is stored.
  bool has_goal_image = false;
  /// Camera names with stored frames, e.g. {"over_shoulder", "wrist"}.
  std::vector<std::string> cameras;
  /// Size of the stored frames, pixels (0 when there are none).
  int frame_width = 0, frame_height = 0;
  /// Control steps per second of the world that ran the episode (stored in env_args).
  double control_hz = 5.0;
  /// The physics engine that simulated it: "mujoco" or "bullet" (sim::to_string(Physics)), so
  /// that a replay runs the same one. Files recorded before the attribute existed read back as
  /// "mujoco".
  std::string physics = "mujoco";
  /// How the episode's start was drawn and its actions executed. Files recorded before the
  /// attribute existed read back as an ordinary start without noise.
  struct Start {
    /// The tasks whose goals a staged start set up (sim/staged_start.h); empty if none.
    std::vector<std::string> staged_tasks;
    /// Whether the scripted expert set them up by doing those tasks
    /// (EpisodeOptions::staged_by_expert) rather than by placing their objects.
    bool staged_by_expert = false;
    /// Whether the scripted expert, staging or demonstrating, put things down at spots drawn
    /// from the seed (station demos --random-placement) rather than at the clearest spot.
    bool random_placement = false;
    /// Whether the arm started away from home (EpisodeOptions::arm_start_probability).
    bool arm_started_away = false;
    /// The DART noise the world executed the recorded actions with (station demos --noise),
    /// metres of standard deviation per axis; 0 when the actions ran as recorded.
    double action_noise_m = 0.0;
    /// Whether it began where the world was left (the station's "start from here"), not from a
    /// reset to its task's start and seed.
    bool from_here = false;
    bool operator==(const Start&) const = default;
  };
  Start start;
};

/// A recorded episode: the summary plus its trajectory. With T = summary.steps:
/// `states` has T + 1 entries (before each action, then the final state), `actions` T,
/// `proprio` T + 1 (matching states), `step_wall_s` T, `sub_goals_met` T + 1 rows of one flag
/// per sub-goal (matching states), each camera in `frames` T + 1 images of one size, and
/// `object_states` T + 1 object states (sim/object_state.h; matching states) or none where the
/// file predates them (object_states_of() derives them from the saved states).
struct EpisodeRecord {
  EpisodeSummary summary;
  std::vector<WorldState> states;
  std::vector<Action> actions;
  std::vector<Proprio> proprio;
  std::vector<double> step_wall_s;
  std::vector<std::vector<std::uint8_t>> sub_goals_met;
  std::map<std::string, std::vector<Image>> frames;
  std::optional<Image> goal_image;
  std::vector<std::vector<double>> object_states;
};

/// The reward of each step (T values): 1 where the task holds, every sub-goal met, in the state
/// the step's action led to, else 0.
std::vector<double> episode_rewards(const EpisodeRecord& record);

/// Whether `id` is a valid episode id (1 to 64 characters of [A-Za-z0-9_-]); ids name files, so
/// nothing else (no '/', no '.') is ever accepted.
bool is_valid_episode_id(std::string_view id);

/// The id of an episode started at `started_at`, sorting by time:
/// `<UTC yyyymmddThhmmssmmm>-<scene>-<task>-s<seed>`, e.g.
/// `20261213T061500123-drawer-open_drawer-s7`. Characters outside [A-Za-z0-9_-] become '_' and,
/// past 64 characters, the scene and task are shortened (the time and seed always stay), so the
/// result is always a valid id. Episodes of the same scene, task and seed started within the
/// same millisecond get the same id.
std::string make_episode_id(std::chrono::system_clock::time_point started_at,
                            std::string_view scene, std::string_view task, std::uint64_t seed);

/// `time` as UTC ISO 8601 with milliseconds, e.g. "2026-12-13T06:15:00.123Z" (the format of
/// EpisodeSummary::started_at).
std::string format_utc_timestamp(std::chrono::system_clock::time_point time);

/// The summary of an episode run_episode ran (its id made from `started`, scene, task,
/// instruction, driver, seed, length, score, error and wall time) with `kind`; cameras, frame
/// size, goal image and checkpoint are left for the caller.
EpisodeSummary summarise_episode(const EpisodeResult& episode, std::string kind,
                                 std::chrono::system_clock::time_point started);

/// Throws InputError naming the record's id and the first inconsistency: an invalid id, array
/// lengths that disagree with `summary.steps`, frames of mixed sizes, a non-finite action.
void validate_episode_record(const EpisodeRecord& record);

/// Writes one episode as an HDF5 file in robomimic's layout:
///   /data                     attrs: total (samples), env_args (JSON: scene, control_hz)
///   /data/demo_0              attrs: num_samples, format, every EpisodeSummary field but
///                             recorded_score (progress and sub-goals as JSON)
///   /data/demo_0/actions      float64 [T, 7]
///   /data/demo_0/states       float64 [T, D]   state before each action
///   /data/demo_0/final_state  float64 [D]
///   /data/demo_0/rewards      float64 [T]      1 where the task holds after the action
///   /data/demo_0/dones        uint8   [T]      1 on the last step
///   /data/demo_0/sub_goals_met uint8  [T + 1, K]
///   /data/demo_0/step_wall_s  float64 [T]
///   /data/demo_0/obs/proprio  float64 [T, 7]   (and next_obs/proprio, shifted by one)
///   /data/demo_0/obs/object   float64 [T, D]   object state (sim/object_state.h), when recorded;
///                             next_obs/object and final_obs/object likewise
///   /data/demo_0/obs/<camera>_image uint8 [T, H, W, 3]  (final frames in next_obs likewise)
///   /data/demo_0/final_obs/proprio, final_obs/<camera>_image  the entry after the last
///                             action ([7], [H, W, 3]), so that an episode of 0 steps keeps its one
///   /data/demo_0/goal_image   uint8   [H, W, 3] when present
/// Images are chunked one frame per chunk and deflate-compressed. `error` is an attribute only
/// when the episode has one.
/// The file is written to a temporary name beside `path`, flushed to disk and renamed onto
/// `path`, so `path` is either absent or complete. Validates first; throws InputError naming
/// the path or the bad field.
void write_episode_file(const EpisodeRecord& record, const std::filesystem::path& path);

/// What read_episode_file reads: everything, or everything but the camera frames (the bulk of
/// a file; the goal image is still read).
enum class EpisodeContent { kEverything, kWithoutFrames };

/// Reads a file written by write_episode_file. Throws InputError naming the file and what is
/// missing or malformed (not HDF5, wrong format attribute, a dataset of the wrong shape). With
/// kWithoutFrames, `frames` is left empty.
EpisodeRecord read_episode_file(const std::filesystem::path& path,
                                EpisodeContent content = EpisodeContent::kEverything);

/// Reads only the attributes of an episode file (fast: no trajectory, no frames); throws as
/// read_episode_file does.
EpisodeSummary read_episode_summary(const std::filesystem::path& path);

/// Reads one stored frame (index 0..T) of one camera; throws InputError naming the file, the
/// camera (listing the stored ones) or the index (with the valid range).
Image read_episode_frame(const std::filesystem::path& path, std::string_view camera, int index);

/// Writes several episodes into one robomimic dataset file (demo_0 .. demo_N-1 in the order
/// given, /data attrs total and env_args), temporary name then rename; for training exports.
void write_dataset_file(const std::vector<EpisodeRecord>& records,
                        const std::filesystem::path& path);

/// Writes a dataset file as write_dataset_file does, one episode at a time, so that an export
/// holds one episode in memory rather than all of them. Demos are numbered in the order added.
/// The file appears at `path` only on commit(); a writer destroyed before that removes its
/// temporary file and leaves `path` as it was. Movable, not copyable; a moved-from writer may only
/// be destroyed or assigned to.
class DatasetFileWriter final {
 public:
  /// Creates the temporary file beside `path`; throws InputError naming `path`.
  explicit DatasetFileWriter(std::filesystem::path path);
  ~DatasetFileWriter();
  DatasetFileWriter(DatasetFileWriter&&) noexcept;
  DatasetFileWriter& operator=(DatasetFileWriter&&) noexcept;
  DatasetFileWriter(const DatasetFileWriter&) = delete;
  DatasetFileWriter& operator=(const DatasetFileWriter&) = delete;

  /// Validates and appends `record` as the next demo. Throws InputError naming the record's id
  /// for an invalid record or a control rate that differs from the first record's.
  void add(const EpisodeRecord& record);
  /// Demos added so far.
  int episodes() const;
  /// Writes /data's attributes, flushes the file to disk and renames it onto `path`. Throws
  /// InputError naming `path`; a writer can be committed once.
  void commit();

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

/// The number of demos N in a dataset file (as write_dataset_file and DatasetFileWriter write
/// it), counted from /data's groups demo_0 .. demo_<N-1> (members of /data not named demo_* are
/// not demos), and checked against /data's `total` attribute, the number of samples. Reads one
/// attribute per demo. Throws InputError naming the file and the problem for a file that is
/// missing, not HDF5 or without /data; a demo_* name that is not demo_<n> ("demo_01"); demos
/// numbered with a gap; and a `total` that differs from the sum of the demos' num_samples.
/// An episode file is a dataset file of one demo.
int dataset_file_episodes(const std::filesystem::path& path);

/// Reads only the attributes of demo_<index> of a dataset file, as read_episode_summary reads
/// demo_0 of an episode file. Looks up only that demo (a file's consistency as a whole is
/// dataset_file_episodes's to check), so reading every demo in turn costs one open per demo.
/// Throws InputError naming the file, the index and the valid range 0..N-1 for an index outside
/// it, and otherwise naming the file, the demo and what is missing or malformed.
EpisodeSummary read_dataset_summary(const std::filesystem::path& path, int index);

/// Reads demo_<index> of a dataset file as read_episode_file reads an episode file (with
/// kWithoutFrames, `frames` is left empty): the index-th record given to write_dataset_file or
/// DatasetFileWriter::add, every field as it was written. Throws as read_dataset_summary does,
/// naming the demo for a missing dataset or one of the wrong shape.
EpisodeRecord read_dataset_episode(const std::filesystem::path& path, int index,
                                   EpisodeContent content = EpisodeContent::kEverything);

}  // namespace tra::sim
