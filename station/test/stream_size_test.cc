// `station serve --stream-size`: the stream renders at the size asked even where it exceeds the
// scene's offscreen buffer (640 x 480), the recorded frames and review video keep theirs, and a
// size beyond the limit is refused before the station listens.

#include <gtest/gtest.h>

#include <chrono>
#include <cstdint>
#include <filesystem>
#include <fstream>
#include <optional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "base/clock.h"
#include "base/station_process.h"
#include "net/ws_client.h"
#include "sim/physics/world.h"
#include "sim/render/renderer.h"
#include "sim/scene/scene.h"
#include "sim/tasks/task.h"
#include "test/decoded_video.h"

namespace tra::station {
namespace {

using nlohmann::json;
using std::chrono::milliseconds;
using std::chrono::seconds;

constexpr const char* kHost = "127.0.0.1";

cv::Mat decode_jpeg(const std::string& jpeg) {
  const std::vector<std::uint8_t> bytes(jpeg.begin(), jpeg.end());
  return cv::imdecode(bytes, cv::IMREAD_COLOR);
}

// the mean absolute difference per channel between a decoded BGR frame and an RGB render
double mean_difference(const cv::Mat& decoded, const sim::Image& expected) {
  cv::Mat expected_bgr;
  cv::cvtColor(cv::Mat(expected.height, expected.width, CV_8UC3,
                       const_cast<std::uint8_t*>(expected.rgb.data())),
               expected_bgr, cv::COLOR_RGB2BGR);
  return cv::norm(decoded, expected_bgr, cv::NORM_L1) /
         (static_cast<double>(expected.width) * expected.height * 3);
}

TEST(StreamSizeTest, A1280x720StreamOfA640x480SceneSendsFramesOfThatSizeShowingTheScene) {
  // the scene's own offscreen buffer is smaller than the stream: the renderer must enlarge it
  sim::Scene scene = sim::load_scene("drawer");
  const sim::Task task = sim::find_task(scene, "open_drawer");
  sim::World world(std::move(scene));
  ASSERT_EQ(world.model()->vis.global.offwidth, 640);
  ASSERT_EQ(world.model()->vis.global.offheight, 480);

  const auto recordings = fresh_dir("stream-size-test");
  {
    StationProcess station(STATION_BINARY, {"--scene", "drawer", "--recordings",
                                            recordings.string(), "--stream-size", "1280x720",
                                            "--fps", "5"});
    EXPECT_NE(station.output().find("stream 1280x720"), std::string::npos) << station.output();
    WsClient ws(kHost, station.port());
    const auto welcome = ws.wait_event("welcome", seconds(10));
    ASSERT_TRUE(welcome) << "no welcome";
    EXPECT_EQ((*welcome)["stream"]["width"], 1280);
    EXPECT_EQ((*welcome)["stream"]["height"], 720);
    ws.send_json({{"type", "reset"}, {"task", "open_drawer"}, {"seed", 7}});
    ASSERT_TRUE(ws.wait_event_until(
        "status", [](const json& s) { return s["seed"] == 7 && s["task"] == "open_drawer"; },
        seconds(20)));
    const std::int64_t after = wall_clock_ms();

    const auto frame = next_frame(ws, "over_shoulder", after, seconds(30), milliseconds(5000));
    ASSERT_TRUE(frame) << "no over_shoulder frame arrived";
    EXPECT_EQ(frame->header["width"], 1280);
    EXPECT_EQ(frame->header["height"], 720);
    const cv::Mat decoded = decode_jpeg(frame->jpeg);
    ASSERT_FALSE(decoded.empty()) << "the frame is not a JPEG";
    ASSERT_EQ(decoded.cols, 1280);
    ASSERT_EQ(decoded.rows, 720);
    // the same state rendered here at that size: the streamed frame shows it, all of it
    world.reset(7, task.start);
    sim::Renderer renderer(world.model(), sim::RendererOptions{}.fit_image(1280, 720));
    const double difference =
        mean_difference(decoded, renderer.render(world.data(), "over_shoulder", 1280, 720));
    EXPECT_LT(difference, 4.0) << "streamed frame differs from the scene's render";
    world.reset(8, task.start);
    EXPECT_GT(mean_difference(decoded, renderer.render(world.data(), "over_shoulder", 1280, 720)),
              difference)
        << "a different seed should look different";

    const auto wrist = next_frame(ws, "wrist", after, seconds(30), milliseconds(5000));
    ASSERT_TRUE(wrist) << "no wrist frame arrived";
    const cv::Mat wrist_decoded = decode_jpeg(wrist->jpeg);
    EXPECT_EQ(wrist_decoded.cols, 640);
    EXPECT_EQ(wrist_decoded.rows, 360);

    // an episode recorded meanwhile keeps its own sizes: 128 x 128 frames, a 320 x 240 video
    ws.send_json({{"type", "start"}, {"driver", "expert"}});
    ASSERT_TRUE(ws.wait_event_until(
        "status",
        [](const json& s) { return s["episode"].is_object() && s["episode"]["step"] >= 2; },
        seconds(60)));
    ws.send_json({{"type", "stop"}});
    const auto recorded = ws.wait_event("recorded", seconds(60));
    ASSERT_TRUE(recorded) << "no recorded event";
    const std::string id = (*recorded)["id"];
    const HttpResult recorded_frame =
        http_request(kHost, station.port(), "/api/episodes/" + id + "/frames/over_shoulder/0.jpg");
    ASSERT_EQ(recorded_frame.status, 200) << recorded_frame.body;
    const cv::Mat small = decode_jpeg(recorded_frame.body);
    EXPECT_EQ(small.cols, 128);
    EXPECT_EQ(small.rows, 128);
    const HttpResult video = http_request(kHost, station.port(), "/api/episodes/" + id + "/video");
    if (video.status == 200) {  // an OpenCV without a working codec records no video
      const std::filesystem::path copy = recordings / "served-video.mp4";
      std::ofstream(copy, std::ios::binary) << video.body;
      const DecodedVideo decoded_video = decode_video(copy);
      EXPECT_GT(decoded_video.frames, 1);
      EXPECT_EQ(decoded_video.width, 320);
      EXPECT_EQ(decoded_video.height, 240);
    }
  }
  std::filesystem::remove_all(recordings);
}

TEST(StreamSizeTest, AStreamSizeBeyond1920x1080IsRefusedBeforeListeningNamingTheFlag) {
  const auto recordings = fresh_dir("stream-size-refused");
  for (const std::string size : {"4000x4000", "1921x1080", "1920x1081"}) {
    const auto [status, output] =
        run_command(std::string(STATION_BINARY) + " serve --port 0 --stream-size " + size +
                    " --recordings " + recordings.string());
    EXPECT_EQ(status, 2) << size << ": " << output;
    EXPECT_NE(output.find("--stream-size " + size + ": at most 1920x1080"), std::string::npos)
        << output;
    EXPECT_EQ(output.find("listening"), std::string::npos) << output;
  }
  std::filesystem::remove_all(recordings);
}

}  // namespace
}  // namespace tra::station
