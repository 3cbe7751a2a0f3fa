#include "goal_gallery.h"

#include <map>
#include <mutex>
#include <tuple>

#include "sim/episode.h"
#include "sim/error.h"
#include "sim/expert.h"
#include "sim/scene.h"
#include "sim/task.h"
#include "sim/world.h"

namespace tra::station {

namespace fs = std::filesystem;

namespace {
// the goal state of a task is where the scripted expert leaves seed 0
constexpr std::uint64_t kGoalSeed = 0;
}  // namespace

struct GoalGallery::Impl {
  fs::path cache_dir;
  sim::RendererOptions renderer_options;
  std::mutex mutex;
  std::map<std::tuple<std::string, std::string, int, int>, sim::Image> cache;

  sim::Image render(const std::string& scene_name, const std::string& task_id, int width,
                    int height) {
    sim::Scene scene = sim::load_scene(scene_name);
    const sim::Task task = sim::find_task(scene, task_id);
    sim::World world(std::move(scene));
    sim::ScriptedExpert expert(task.expert);
    sim::EpisodeOptions options;
    options.record = false;
    options.stop_on_success = false;
    sim::run_episode(world, task, expert, kGoalSeed, options);
    sim::Renderer renderer(world.model(), renderer_options);
    return renderer.render(world.data(), "over_shoulder", width, height);
  }
};

GoalGallery::GoalGallery(fs::path cache_dir, sim::RendererOptions renderer)
    : impl_(std::make_unique<Impl>()) {
  impl_->cache_dir = std::move(cache_dir);
  impl_->renderer_options = renderer;
}

GoalGallery::~GoalGallery() = default;

sim::Image GoalGallery::goal_image(const std::string& scene, const std::string& task, int width,
                                   int height) {
  std::lock_guard lock(impl_->mutex);
  const auto key = std::make_tuple(scene, task, width, height);
  if (const auto it = impl_->cache.find(key); it != impl_->cache.end()) return it->second;
  const fs::path file = impl_->cache_dir / scene /
                        (task + "-" + std::to_string(width) + "x" + std::to_string(height) + ".png");
  sim::Image image;
  if (fs::exists(file)) {
    image = sim::read_png(file.string());
  } else {
    image = impl_->render(scene, task, width, height);
    fs::create_directories(file.parent_path());
    // the encoder goes by the extension, so the partial file keeps ".png"
    const fs::path partial = fs::path(file).replace_extension(".partial.png");
    sim::write_png(image, partial.string());
    fs::rename(partial, file);
  }
  impl_->cache[key] = image;
  return image;
}

}  // namespace tra::station
