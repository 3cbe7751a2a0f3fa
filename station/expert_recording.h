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

/// What record_expert_episode renders besides the physics.
struct ExpertRecordingOptions {
  /// Cameras whose frames are stored, each at frame_width x frame_height pixels.
  std::vector<std::string> cameras = {"over_shoulder", "wrist"};
  int frame_width = 128;
  int frame_height = 128;
  /// Called for every state of the episode (the start, then after each step) once its frames
  /// are rendered, e.g. to write a larger video of it.
  std::function<void(const sim::World&, const sim::TaskProgress&)> on_state;
};

/// Runs the scripted expert on `task` from `seed` until its plan ends (past success) and returns
/// the episode as a record ready for sim::write_episode_file: id from sim::make_episode_id, kind
/// "eval", driver "expert", the frames of each camera rendered by `renderer` (made for `world`'s
/// model), the sub-goals met in every state and the wall time of every step (the expert's
/// decision, the physics and the task check; rendering excluded).
sim::EpisodeRecord record_expert_episode(sim::World& world, sim::Renderer& renderer,
                                         const sim::Task& task, std::uint64_t seed,
                                         const ExpertRecordingOptions& options = {});

}  // namespace tra::station
