#pragma once

#include <filesystem>
#include <memory>
#include <string>

#include "sim/render/image.h"
#include "sim/render/renderer.h"

namespace tra::station {

/// Goal images of tasks: the `over_shoulder` view of a task's goal state, taken at the end of a
/// scripted-expert episode of the task with seed 0. Rendered on first request (with its own
/// world and EGL context) and cached in memory and as PNG under
/// `cache_dir/SCENE/FINGERPRINT/`, the fingerprint taken over the scene's compiled model, its
/// manifest and its tasks, so that editing any of them renders the goals anew. A change to the
/// expert's code alone is not seen: delete the cache folder then.
/// Thread-safe: one request renders at a time; others wait for it.
class GoalGallery final {
 public:
  GoalGallery(std::filesystem::path cache_dir, sim::RendererOptions renderer = {});
  ~GoalGallery();
  GoalGallery(const GoalGallery&) = delete;
  GoalGallery& operator=(const GoalGallery&) = delete;

  /// The goal image of `task` of `scene` at width x height. Throws sim::InputError for an
  /// unknown scene or task; can take seconds the first time (cloth tasks).
  sim::Image goal_image(const std::string& scene, const std::string& task, int width, int height);

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace tra::station
