#include "live/goal_gallery.h"

#include <cstdlib>
#include <fstream>

#include <gtest/gtest.h>

#include "base/station_process.h"
#include "sim/base/error.h"
#include "sim/render/image.h"
#include "sim/scene/scene.h"

namespace tra::station {
namespace {

namespace fs = std::filesystem;

constexpr int kWidth = 64, kHeight = 48;
const std::string kTask = "close_drawer";

sim::Image solid(std::uint8_t r, std::uint8_t g, std::uint8_t b) {
  sim::Image image{kWidth, kHeight, {}};
  for (int i = 0; i < kWidth * kHeight; ++i) image.rgb.insert(image.rgb.end(), {r, g, b});
  return image;
}

// the one cached file of the scene's goal, wherever the fingerprint put it
std::vector<fs::path> cached_files(const fs::path& cache, const std::string& scene) {
  std::vector<fs::path> files;
  for (const auto& entry : fs::recursive_directory_iterator(cache / scene)) {
    if (entry.is_regular_file()) files.push_back(entry.path());
  }
  return files;
}

class GoalGalleryTest : public ::testing::Test {
 protected:
  void TearDown() override { unsetenv("TRA_SCENES"); }
  fs::path cache_ = fresh_dir("goal-cache");
};

TEST_F(GoalGalleryTest, RendersOnceAndReadsTheCachedFileAfterwards) {
  const sim::Image rendered = GoalGallery(cache_).goal_image("drawer", kTask, kWidth, kHeight);
  ASSERT_EQ(rendered.width, kWidth);
  ASSERT_EQ(rendered.height, kHeight);
  const std::vector<fs::path> files = cached_files(cache_, "drawer");
  ASSERT_EQ(files.size(), 1u);
  EXPECT_EQ(files[0].filename(), kTask + "-64x48.png");
  EXPECT_EQ(files[0].parent_path().filename().string().size(), 16u) << files[0];

  // a new gallery (a restarted station) takes the file as it is, without rendering
  sim::write_png(solid(255, 0, 0), files[0].string());
  const sim::Image read = GoalGallery(cache_).goal_image("drawer", kTask, kWidth, kHeight);
  EXPECT_EQ(read.rgb, solid(255, 0, 0).rgb);
}

TEST_F(GoalGalleryTest, AnEditedSceneRendersItsGoalsAnew) {
  GoalGallery(cache_).goal_image("drawer", kTask, kWidth, kHeight);
  const fs::path stale = cached_files(cache_, "drawer").at(0);
  sim::write_png(solid(255, 0, 0), stale.string());

  // the same scenes with the drawer's manifest edited
  const fs::path scenes = fresh_dir("goal-scenes");
  fs::copy(sim::scenes_dir(), scenes, fs::copy_options::recursive);
  std::ifstream in(scenes / "drawer.json");
  std::string manifest((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  in.close();
  const std::string key = "\"description\": \"";
  manifest.insert(manifest.find(key) + key.size(), "Edited. ");
  std::ofstream(scenes / "drawer.json") << manifest;
  setenv("TRA_SCENES", scenes.c_str(), 1);

  const sim::Image fresh = GoalGallery(cache_).goal_image("drawer", kTask, kWidth, kHeight);
  EXPECT_NE(fresh.rgb, solid(255, 0, 0).rgb) << "the stale cached goal was served";
  EXPECT_EQ(cached_files(cache_, "drawer").size(), 2u);
  fs::remove_all(scenes);
}

TEST_F(GoalGalleryTest, UnknownSceneOrTaskIsAnInputError) {
  GoalGallery gallery(cache_);
  EXPECT_THROW(gallery.goal_image("atlantis", kTask, kWidth, kHeight), sim::InputError);
  EXPECT_THROW(gallery.goal_image("drawer", "juggle", kWidth, kHeight), sim::InputError);
}

}  // namespace
}  // namespace tra::station
