// The video a person scores from: frames spread over the physics substeps of each control step,
// at the size asked for, encoded into a video that decodes with that size and frame count; the
// policy's own frames as the fallback; bad sizes and rates refused.

#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <stdexcept>
#include <string>

#include "base/station_process.h"
#include "sim/physics/world.h"
#include "sim/render/renderer.h"
#include "sim/scene/scene.h"
#include "sim/tasks/task.h"
#include "store/expert_recording.h"
#include "store/review_video.h"
#include "test/decoded_video.h"

namespace tra::station {
namespace {

namespace fs = std::filesystem;

// mean absolute difference of two same-sized images, per channel value
double difference(const sim::Image& a, const sim::Image& b) {
  double sum = 0;
  for (std::size_t i = 0; i < a.rgb.size(); ++i) sum += std::abs(a.rgb[i] - b.rgb[i]);
  return sum / static_cast<double>(a.rgb.size());
}

class ReviewVideoTest : public ::testing::Test {
 protected:
  ReviewVideoTest()
      : world_(sim::load_scene("drawer")),
        renderer_(world_.model()),
        task_(sim::find_task(world_.scene(), "close_drawer")),
        dir_(fresh_dir("review-video")) {}
  ~ReviewVideoTest() override { fs::remove_all(dir_); }

  sim::World world_;
  sim::Renderer renderer_;
  sim::Task task_;
  fs::path dir_;
};

TEST_F(ReviewVideoTest, RunsAtTheSmallestMultipleOfTheControlRate) {
  ASSERT_DOUBLE_EQ(world_.options().control_hz, 5.0);
  const ReviewVideoCapture fifteen({}, renderer_, world_);
  EXPECT_EQ(fifteen.frames_per_step(), 3);
  EXPECT_DOUBLE_EQ(fifteen.fps(), 15.0);
  const ReviewVideoCapture sixteen({"over_shoulder", 320, 240, 16.0}, renderer_, world_);
  EXPECT_EQ(sixteen.frames_per_step(), 4);
  EXPECT_DOUBLE_EQ(sixteen.fps(), 20.0);
  const ReviewVideoCapture slow({"over_shoulder", 320, 240, 1.0}, renderer_, world_);
  EXPECT_EQ(slow.frames_per_step(), 1);
}

TEST_F(ReviewVideoTest, RefusesSizesAndRatesItCannotRender) {
  auto message = [&](ReviewVideoOptions options) -> std::string {
    try {
      ReviewVideoCapture capture(options, renderer_, world_);
    } catch (const std::invalid_argument& e) {
      return e.what();
    }
    return "";
  };
  EXPECT_NE(message({"over_shoulder", 1280, 720, 15}).find("1280x720 is outside"), std::string::npos);
  EXPECT_NE(message({"over_shoulder", 8, 240, 15}).find("8x240 is outside"), std::string::npos);
  EXPECT_NE(message({"over_shoulder", 320, 240, 0}).find("the physics rate"), std::string::npos);
  EXPECT_NE(message({"over_shoulder", 320, 240, 1e6}).find("the physics rate"), std::string::npos);
}

TEST_F(ReviewVideoTest, AnExpertEpisodeGivesThreeFramesAStepAndAVideoOfThem) {
  ReviewVideoCapture capture({}, renderer_, world_);
  ExpertRecordingOptions options;
  options.cameras.clear();
  options.review_video = &capture;
  sim::EpisodeRecord record = record_expert_episode(world_, nullptr, task_, 3, options);
  record.summary.id = "review";
  const EpisodeVideo video = capture.take();
  const int steps = record.summary.steps;
  ASSERT_GT(steps, 5);
  ASSERT_EQ(static_cast<int>(video.frames.size()), 1 + 3 * steps);
  EXPECT_EQ(video.frames.front().width, 320);
  EXPECT_EQ(video.frames.front().height, 240);
  EXPECT_TRUE(capture.take().frames.empty()) << "take() leaves no frames behind";
  // the arm moves within a step: its three frames differ from one another
  EXPECT_GT(difference(video.frames[1], video.frames[2]), 0.05);
  EXPECT_GT(difference(video.frames[2], video.frames[3]), 0.05);
  // the frame at a step's end shows the state the step ended in
  world_.restore_state(record.states[1]);
  const sim::Image after_first_step = renderer_.render(world_.data(), "over_shoulder", 320, 240);
  EXPECT_LT(difference(video.frames[3], after_first_step), difference(video.frames[1], after_first_step));

  write_episode_video(record, video, dir_ / "review.mp4");
  const DecodedVideo decoded = decode_video(dir_ / "review.mp4");
  EXPECT_EQ(decoded.frames, 1 + 3 * steps);
  EXPECT_EQ(decoded.width, 320);
  EXPECT_EQ(decoded.height, 240);
  EXPECT_NEAR(decoded.fps, 15.0, 0.01);
  for (const auto& entry : fs::directory_iterator(dir_)) {
    EXPECT_EQ(entry.path().filename().string().front() == '.', false)
        << "no temporary is left: " << entry.path();
  }
}

TEST_F(ReviewVideoTest, WithoutAReviewVideoThePolicyFramesAreTheVideo) {
  ExpertRecordingOptions options;
  options.cameras = {"over_shoulder"};
  sim::EpisodeRecord record = record_expert_episode(world_, &renderer_, task_, 3, options);
  record.summary.id = "policy";
  write_episode_video(record, {}, dir_ / "policy.mp4");
  const DecodedVideo decoded = decode_video(dir_ / "policy.mp4");
  EXPECT_EQ(decoded.frames, record.summary.steps + 1);
  EXPECT_EQ(decoded.width, 128);
  EXPECT_NEAR(decoded.fps, 5.0, 0.01);

  record.frames.clear();
  record.summary.id = "nothing";
  write_episode_video(record, {}, dir_ / "nothing.mp4");
  EXPECT_FALSE(fs::exists(dir_ / "nothing.mp4")) << "no frames, no video";
}

}  // namespace
}  // namespace tra::station
