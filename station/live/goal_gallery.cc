#include "live/goal_gallery.h"

#include <cstdio>
#include <fstream>
#include <iterator>
#include <map>
#include <mutex>
#include <tuple>
#include <vector>

#include "sim/base/error.h"
#include "sim/episodes/episode.h"
#include "sim/physics/world.h"
#include "sim/scene/scene.h"
#include "sim/tasks/expert.h"
#include "sim/tasks/task.h"

namespace tra::station {

namespace fs = std::filesystem;

namespace {
// the goal state of a task is where the scripted expert leaves seed 0
constexpr std::uint64_t kGoalSeed = 0;

// FNV-1a, 64 bits: a cache key, not a security measure
void hash_bytes(std::uint64_t& hash, const void* data, std::size_t size) {
  const auto* bytes = static_cast<const unsigned char*>(data);
  for (std::size_t i = 0; i < size; ++i) {
    hash ^= bytes[i];
    hash *= 0x100000001b3ULL;
  }
}

void hash_file(std::uint64_t& hash, const fs::path& path) {
  std::ifstream in(path, std::ios::binary);
  const std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  hash_bytes(hash, text.data(), text.size());
}

// What a scene's goal images depend on outside the code: the compiled model (so an edited MJCF,
// an included file or a composite's parameters change it), the manifest's start ranges and the
// task definitions with their expert plans, and the predicates' version. Sixteen hex digits.
std::string scene_fingerprint(const sim::Scene& scene) {
  std::uint64_t hash = 0xcbf29ce484222325ULL;
  const sim::ModelPtr model = sim::load_mjcf(scene.mjcf_path.string());
  std::vector<unsigned char> bytes(static_cast<std::size_t>(mj_sizeModel(model.get())));
  mj_saveModel(model.get(), nullptr, bytes.data(), static_cast<int>(bytes.size()));
  hash_bytes(hash, bytes.data(), bytes.size());
  hash_file(hash, scene.manifest_path);
  hash_bytes(hash, &sim::kPredicateVersion, sizeof sim::kPredicateVersion);  // success decides the frames
  if (sim::scene_has_tasks(scene.name)) hash_file(hash, sim::tasks_file(scene.name));
  char hex[17];
  std::snprintf(hex, sizeof hex, "%016llx", static_cast<unsigned long long>(hash));
  return hex;
}
}  // namespace

struct GoalGallery::Impl {
  fs::path cache_dir;
  sim::RendererOptions renderer_options;
  std::mutex mutex;
  std::map<std::tuple<std::string, std::string, int, int>, sim::Image> cache;
  std::map<std::string, std::string> fingerprints;  // scene -> scene_fingerprint

  const std::string& fingerprint(const std::string& scene_name) {
    auto it = fingerprints.find(scene_name);
    if (it == fingerprints.end()) {
      it = fingerprints.emplace(scene_name, scene_fingerprint(sim::load_scene(scene_name))).first;
    }
    return it->second;
  }

  sim::Image render(const std::string& scene_name, const std::string& task_id, int width,
                    int height) {
    sim::Scene scene = sim::load_scene(scene_name);
    const sim::Task task = sim::find_task(scene, task_id);
    sim::World world(std::move(scene));
    sim::run_expert_episode(world, task, kGoalSeed, /*record=*/false);
    sim::Renderer renderer(world.model(),
                           sim::RendererOptions(renderer_options).fit_image(width, height));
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
  // files of an earlier version of the scene stay under their own fingerprint, unused
  const fs::path file = impl_->cache_dir / scene / impl_->fingerprint(scene) /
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
