#pragma once

#include <cstdint>
#include <functional>
#include <string>
#include <vector>

#include "sim/episodes/episode.h"
#include "sim/episodes/episode_file.h"
#include "sim/physics/world.h"
#include "sim/render/renderer.h"
#include "sim/tasks/task.h"
#include "store/review_video.h"

namespace tra::station {

/// What record_episode renders besides the physics, and how it labels the record.
struct RecordingOptions {
  /// Cameras whose frames are stored, each at frame_width x frame_height pixels; empty records
  /// no frames (state-only data, no renderer needed).
  std::vector<std::string> cameras = {"over_shoulder", "wrist"};
  int frame_width = 128;
  int frame_height = 128;
  /// The record's EpisodeSummary::kind: "eval" for showcases and evaluations, "demo" for
  /// training data.
  std::string kind = "eval";
  /// Start from a staged start where the scene's manifest draws one for the seed (other
  /// objects already in or on their targets; sim/staged_start.h), or from an ordinary one.
  bool staged_start = false;
  /// A staged start whose goals the expert sets up by doing their tasks, unrecorded
  /// (sim::EpisodeOptions::staged_by_expert).
  bool staged_by_expert = false;
  /// The expert that sets staged goals up puts things at spots drawn from the seed
  /// (sim::EpisodeOptions::random_placement); record_expert_episode's own expert does too.
  bool random_placement = false;
  /// How often the arm starts away from home, over the table (sim::EpisodeOptions).
  double arm_start_probability = 0.0;
  /// End at the first success (policies); otherwise run until the driver finishes (the expert,
  /// whose demonstration goes on to its release) or the step limit.
  bool stop_on_success = false;
  /// Called for every state of the episode (the start, then after each step) once its frames
  /// are rendered, e.g. to write a larger video of it.
  std::function<void(const sim::World&, const sim::TaskProgress&)> on_state;
  /// Renders the episode's review video as it runs (its start, then from the physics
  /// substeps), when set; the caller takes the frames afterwards.
  ReviewVideoCapture* review_video = nullptr;
};

/// What record_expert_episode records: RecordingOptions, and how it perturbs the expert.
struct ExpertRecordingOptions : RecordingOptions {
  /// DART-style noise, metres: the world executes the expert's action with N(0, noise) added to
  /// each of dx, dy and dz, clipped to the world's max_translation_m. 0 executes the expert's
  /// action unchanged.
  double translation_noise_m = 0.0;
};

/// Runs `driver` on `task` from `seed` (sim::run_episode) and returns the episode as a record
/// ready for sim::write_episode_file: id from sim::make_episode_id, kind `options.kind`, driver
/// `driver.name()`, the actions executed, the frames of each camera rendered by `renderer` (made
/// for `world`'s model; may be null when options.cameras is empty), the sub-goals met in every
/// state and the wall time of every step (the driver's decision, the physics and the task check;
/// rendering excluded). A failed episode is returned like a successful one (progress.success
/// false). The checkpoint, conditioning and goal image are left for the caller. Throws
/// std::invalid_argument for cameras without a renderer.
sim::EpisodeRecord record_episode(sim::World& world, sim::Renderer* renderer,
                                  const sim::Task& task, sim::Driver& driver, std::uint64_t seed,
                                  const RecordingOptions& options = {});

/// Records the scripted expert on `task` from `seed` until its plan ends (past success; the
/// options' stop_on_success is ignored) as record_episode does, with driver "expert".
///
/// With translation noise, `states` (and proprio, frames, sub-goals) are what the perturbed
/// actions did, while `actions` are the expert's own, noise-free decisions in those states: the
/// labels a policy learns from. Such a record does not replay bit for bit from its actions. The
/// noise comes from a generator seeded from `seed` alone, so the same build, task, seed and
/// noise give the same episode.
///
/// Throws std::invalid_argument for a negative or non-finite noise, or cameras without a
/// renderer.
sim::EpisodeRecord record_expert_episode(sim::World& world, sim::Renderer* renderer,
                                         const sim::Task& task, std::uint64_t seed,
                                         const ExpertRecordingOptions& options = {});

}  // namespace tra::station
