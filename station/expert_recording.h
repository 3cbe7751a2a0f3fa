#pragma once

#include <cstdint>
#include <functional>
#include <string>
#include <vector>

#include "sim/episode_file.h"
#include "sim/renderer.h"
#include "sim/task.h"
#include "sim/world.h"

namespace tra::station {

/// What record_expert_episode renders besides the physics, and how it labels and perturbs it.
struct ExpertRecordingOptions {
  /// Cameras whose frames are stored, each at frame_width x frame_height pixels; empty records
  /// no frames (state-only data, no renderer needed).
  std::vector<std::string> cameras = {"over_shoulder", "wrist"};
  int frame_width = 128;
  int frame_height = 128;
  /// The record's EpisodeSummary::kind: "eval" for showcases, "demo" for training data.
  std::string kind = "eval";
  /// DART-style noise, metres: the world executes the expert's action with N(0, noise) added to
  /// each of dx, dy and dz, clipped to the world's max_translation_m. 0 executes the expert's
  /// action unchanged.
  double translation_noise_m = 0.0;
  /// Start from a staged start where the scene's manifest draws one for the seed (other
  /// objects already in or on their targets; sim/staged_start.h), or from an ordinary one.
  bool staged_start = false;
  /// Called for every state of the episode (the start, then after each step) once its frames
  /// are rendered, e.g. to write a larger video of it.
  std::function<void(const sim::World&, const sim::TaskProgress&)> on_state;
};

/// Runs the scripted expert on `task` from `seed` until its plan ends (past success) and returns
/// the episode as a record ready for sim::write_episode_file: id from sim::make_episode_id, kind
/// `options.kind`, driver "expert", the frames of each camera rendered by `renderer` (made for
/// `world`'s model; may be null when options.cameras is empty), the sub-goals met in every state
/// and the wall time of every step (the expert's decision, the physics and the task check;
/// rendering excluded). A failed episode is returned like a successful one (progress.success
/// false).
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
