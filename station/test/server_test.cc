// The station server as a client sees it: a real `station serve` on loopback, a real HTTP and
// WebSocket client.

#include <gtest/gtest.h>

#include <array>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <functional>
#include <optional>
#include <string>
#include <thread>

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

class ServerTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    recordings_ = new std::filesystem::path(fresh_dir("server-test"));
    station_ = new StationProcess(STATION_BINARY, {"--scene", "drawer", "--recordings", recordings_->string(),
                                   "--stream-size", "320x240"});
  }
  static void TearDownTestSuite() {
    delete station_;
    std::filesystem::remove_all(*recordings_);
    delete recordings_;
  }

  static HttpResult get(const std::string& target) {
    return http_request(kHost, station_->port(), target);
  }
  static json get_json(const std::string& target, int expected_status = 200) {
    const HttpResult r = get(target);
    EXPECT_EQ(r.status, expected_status) << target << ": " << r.body;
    return json::parse(r.body);
  }
  static std::unique_ptr<WsClient> connect() {
    return std::make_unique<WsClient>(kHost, station_->port());
  }
  static json wait_status(WsClient& ws, const std::function<bool(const json&)>& until,
                          milliseconds timeout = milliseconds(15000)) {
    json last;
    if (auto s = ws.wait_event_until("status", until, timeout, &last)) return *s;
    ADD_FAILURE() << "no matching status; last: " << last.dump();
    return last;
  }

  static std::filesystem::path* recordings_;
  static StationProcess* station_;
};
std::filesystem::path* ServerTest::recordings_ = nullptr;
StationProcess* ServerTest::station_ = nullptr;

TEST_F(ServerTest, ServesThePage) {
  const HttpResult page = get("/");
  ASSERT_EQ(page.status, 200) << page.body;
  EXPECT_NE(page.content_type.find("text/html"), std::string::npos);
  EXPECT_NE(page.body.find("<html"), std::string::npos);
}

TEST_F(ServerTest, ApiDescribesScenesAndTasks) {
  // the EGL platform is named before any viewer asked for a frame
  json health = get_json("/api/health");
  for (int i = 0; i < 100 && health["egl"].get<std::string>().empty(); ++i) {
    std::this_thread::sleep_for(milliseconds(50));
    health = get_json("/api/health");
  }
  EXPECT_TRUE(health["ok"].get<bool>());
  EXPECT_EQ(health["scene"], "drawer");
  EXPECT_NE(health["egl"].get<std::string>().find("EGL"), std::string::npos) << health.dump();
  const json scenes = get_json("/api/scenes");
  std::vector<std::string> names;
  for (const json& s : scenes) names.push_back(s["name"]);
  EXPECT_EQ(names, sim::list_scenes());
  const json tasks = get_json("/api/tasks?scene=drawer");
  bool found = false;
  for (const json& t : tasks) {
    if (t["id"] == "open_drawer") {
      found = true;
      EXPECT_GE(t["paraphrases"].size(), 5u);
      EXPECT_FALSE(t["sub_goals"].empty());
    }
  }
  EXPECT_TRUE(found) << tasks.dump();
  const json unknown = get_json("/api/tasks?scene=atlantis", 404);
  EXPECT_NE(unknown["error"].get<std::string>().find("atlantis"), std::string::npos);
}

TEST_F(ServerTest, BadRequestsGetClearErrorsAndTheServerStaysUp) {
  for (const char* traversal :
       {"/api/episodes/..%2F..%2Fetc%2Fpasswd", "/api/episodes/../../etc/passwd",
        "/api/episodes/..%2F..%2Fetc%2Fpasswd/frames/wrist/0.jpg"}) {
    const HttpResult r = get(traversal);
    EXPECT_EQ(r.status, 400) << traversal << ": " << r.body;
    EXPECT_NE(r.body.find("invalid episode id"), std::string::npos) << r.body;
  }
  EXPECT_EQ(get("/../../etc/passwd").status, 400);
  const HttpResult missing = get("/api/episodes/no_such_episode");
  EXPECT_EQ(missing.status, 404);
  EXPECT_NE(missing.body.find("no_such_episode"), std::string::npos);
  EXPECT_EQ(get("/api/nothing_here").status, 404);
  EXPECT_EQ(get("/api/episodes?success=maybe").status, 400);
  const HttpResult label = get("/api/episodes?human=great");
  EXPECT_EQ(label.status, 400);
  EXPECT_NE(label.body.find("human label 'great'"), std::string::npos) << label.body;
  EXPECT_EQ(get("/api/episodes?human=none").status, 200);
  const HttpResult engine = get("/api/episodes?physics=havok");
  EXPECT_EQ(engine.status, 400);
  EXPECT_NE(engine.body.find("query 'physics': expected mujoco or bullet, got 'havok'"), std::string::npos) << engine.body;
  EXPECT_EQ(get("/api/episodes?physics=bullet").status, 200);
  EXPECT_EQ(get("/api/episodes?limit=-3").status, 400);
  // a decoded '/' must not make the path absolute: /%2Fetc%2Fhostname is not /etc/hostname
  for (const char* escape : {"/%2Fetc%2Fhostname", "/%2e%2e/%2e%2e/etc/hostname", "/a%5C..%5C..%5Cetc"}) {
    const HttpResult traversal = get(escape);
    EXPECT_EQ(traversal.status, 400) << escape << ": " << traversal.body.substr(0, 200);
  }
  EXPECT_EQ(get("/%-1").status, 400) << "a signed escape is not two hex digits";
  const HttpResult post = http_request(kHost, station_->port(), "/api/health", "POST", "{}");
  EXPECT_EQ(post.status, 405);
  const HttpResult huge = http_request(kHost, station_->port(), "/api/episodes/x/scores", "POST",
                                       std::string(200 * 1024, 'x'));
  EXPECT_EQ(huge.status, 413);
  EXPECT_EQ(get("/api/health").status, 200);
}

TEST_F(ServerTest, StreamsJpegFramesThatShowTheScene) {
  auto ws = connect();
  const auto welcome = ws->wait_event("welcome", seconds(5));
  ASSERT_TRUE(welcome) << "no welcome";
  EXPECT_EQ((*welcome)["stream"]["width"], 320);
  ws->send_json({{"type", "reset"}, {"task", "open_drawer"}, {"seed", 7}});
  wait_status(*ws, [](const json& s) { return s["seed"] == 7 && s["task"] == "open_drawer"; });
  const std::int64_t after = wall_clock_ms();
  const auto frame = next_frame(*ws, "over_shoulder", after);
  ASSERT_TRUE(frame) << "no frame arrived";
  EXPECT_EQ(frame->header["width"], 320);
  const std::vector<std::uint8_t> bytes(frame->jpeg.begin(), frame->jpeg.end());
  const cv::Mat decoded = cv::imdecode(bytes, cv::IMREAD_COLOR);
  ASSERT_FALSE(decoded.empty()) << "the frame is not a JPEG";
  ASSERT_EQ(decoded.cols, 320);
  ASSERT_EQ(decoded.rows, 240);

  // the same scene, seed and task rendered here: the streamed frame must show it
  sim::Scene scene = sim::load_scene("drawer");
  const sim::Task task = sim::find_task(scene, "open_drawer");
  sim::World world(std::move(scene));
  world.reset(7, task.start);
  sim::Renderer renderer(world.model());
  const sim::Image expected = renderer.render(world.data(), "over_shoulder", 320, 240);
  cv::Mat expected_bgr;
  cv::cvtColor(cv::Mat(240, 320, CV_8UC3, const_cast<std::uint8_t*>(expected.rgb.data())),
               expected_bgr, cv::COLOR_RGB2BGR);
  const double mean_difference = cv::norm(decoded, expected_bgr, cv::NORM_L1) / (320.0 * 240 * 3);
  EXPECT_LT(mean_difference, 4.0) << "streamed frame differs from the scene's render";
  // and a different seed looks different (the test can fail)
  world.reset(8, task.start);
  const sim::Image other = renderer.render(world.data(), "over_shoulder", 320, 240);
  cv::Mat other_bgr;
  cv::cvtColor(cv::Mat(240, 320, CV_8UC3, const_cast<std::uint8_t*>(other.rgb.data())), other_bgr,
               cv::COLOR_RGB2BGR);
  EXPECT_GT(cv::norm(decoded, other_bgr, cv::NORM_L1) / (320.0 * 240 * 3), mean_difference);

  const auto wrist = next_frame(*ws, "wrist");
  ASSERT_TRUE(wrist);
  EXPECT_EQ(wrist->header["width"], 160);
}

TEST_F(ServerTest, TeleopCommandsMoveTheArm) {
  auto ws = connect();
  ws->send_json({{"type", "reset"}, {"task", "open_drawer"}, {"seed", 3}});
  const json before = wait_status(*ws, [](const json& s) { return s["seed"] == 3; });
  const double x0 = before["ee"][0], z0 = before["ee"][2];
  for (int i = 0; i < 10; ++i) {
    ws->send_json({{"type", "teleop"}, {"seq", i + 1}, {"action", {0.02, 0, 0.01, 0, 0, 0, 1}}});
    std::this_thread::sleep_for(milliseconds(100));
  }
  const json after = wait_status(*ws, [&](const json& s) {
    return s["mode"] == "idle" && s["ee"][0].get<double>() > x0 + 0.03;
  });
  EXPECT_GT(after["ee"][0].get<double>(), x0 + 0.03);
  EXPECT_GT(after["ee"][2].get<double>(), z0 + 0.01);
  // frames carry the command that moved them
  const auto frame = next_frame(*ws, "over_shoulder");
  ASSERT_TRUE(frame);
  EXPECT_EQ(frame->header["cmd_seq"], 10);
}

TEST_F(ServerTest, MalformedAndUnknownCommandsGetErrorsAndTheConnectionStays) {
  auto ws = connect();
  ws->send_text("{not json");
  auto error = ws->wait_event("error", seconds(5));
  ASSERT_TRUE(error);
  EXPECT_NE((*error)["message"].get<std::string>().find("malformed JSON"), std::string::npos);
  ws->send_json({{"type", "fly"}});
  error = ws->wait_event("error", seconds(5));
  ASSERT_TRUE(error);
  EXPECT_NE((*error)["message"].get<std::string>().find("unknown command 'fly'"), std::string::npos);
  ws->send_json({{"type", "teleop"}, {"action", {0, 0, "up", 0, 0, 0, 1}}});
  error = ws->wait_event("error", seconds(5));
  ASSERT_TRUE(error);
  EXPECT_NE((*error)["message"].get<std::string>().find("action[2]"), std::string::npos);
  for (const json& seq : {json(1e300), json(-3), json(2.5)}) {
    ws->send_json({{"type", "teleop"}, {"seq", seq}, {"action", {0.01, 0, 0, 0, 0, 0, 1}}});
    error = ws->wait_event("error", seconds(5));
    ASSERT_TRUE(error) << "seq " << seq.dump() << " was taken";
    EXPECT_NE((*error)["message"].get<std::string>().find("'seq' must be a whole number"), std::string::npos);
  }
  ws->send_json({{"type", "reset"}, {"task", "juggle"}});
  error = ws->wait_event("error", seconds(5));
  ASSERT_TRUE(error);
  EXPECT_NE((*error)["message"].get<std::string>().find("no task 'juggle'"), std::string::npos);
  ws->send_json({{"type", "start"}, {"driver", "policy"}});
  error = ws->wait_event("error", seconds(5));
  ASSERT_TRUE(error);
  EXPECT_NE((*error)["message"].get<std::string>().find("no policy is loaded"), std::string::npos);
  ws->send_json({{"type", "ping"}, {"t", 42}});
  const auto pong = ws->wait_event("pong", seconds(5));
  ASSERT_TRUE(pong) << "the connection did not survive the bad commands";
  EXPECT_EQ((*pong)["t"], 42);
}

TEST_F(ServerTest, OversizeMessageIsRefusedAndTheServerStaysUp) {
  {
    auto ws = connect();
    ws->send_text(std::string(100 * 1024, 'x'));
    const auto error = ws->wait_event("error", seconds(5));
    ASSERT_TRUE(error);
    EXPECT_NE((*error)["message"].get<std::string>().find("larger than 65536"), std::string::npos);
    ws->send_json({{"type", "ping"}, {"t", 2}});
    EXPECT_TRUE(ws->wait_event("pong", seconds(5))) << "an oversize message must not close the connection";
  }
  {
    auto ws = connect();
    try {
      ws->send_text(std::string(4 * 1024 * 1024, 'x'));  // absurd: the connection closes
    } catch (const std::exception&) {
      // the server may close before the whole message is written
    }
    while (ws->read(seconds(5))) {
    }
    EXPECT_TRUE(ws->closed());
  }
  auto again = connect();
  again->send_json({{"type", "ping"}, {"t", 1}});
  EXPECT_TRUE(again->wait_event("pong", seconds(5)));
}

TEST_F(ServerTest, ForeignOriginIsRefused) {
  EXPECT_THROW(WsClient(kHost, station_->port(), "/ws", "http://evil.example"), std::runtime_error);
  const std::string own = "http://127.0.0.1:" + std::to_string(station_->port());
  EXPECT_NO_THROW(WsClient(kHost, station_->port(), "/ws", own));
}

TEST_F(ServerTest, OneOperatorAtATime) {
  auto first = connect();
  auto second = connect();
  first->send_json({{"type", "take_control"}});
  const auto control = first->wait_event("control", seconds(5));
  ASSERT_TRUE(control);
  second->send_json({{"type", "teleop"}, {"action", {0.01, 0, 0, 0, 0, 0, 1}}});
  const auto refused = second->wait_event("error", seconds(5));
  ASSERT_TRUE(refused);
  EXPECT_NE((*refused)["message"].get<std::string>().find("holds the control lock"), std::string::npos);
  first.reset();  // the holder leaves: the lock is free again
  std::this_thread::sleep_for(milliseconds(300));
  second->send_json({{"type", "take_control"}});
  std::optional<json> mine;
  do {
    mine = second->wait_event("control", seconds(5));
  } while (mine && !(*mine)["you"].get<bool>());
  ASSERT_TRUE(mine) << "the second viewer never got the lock";
  second->send_json({{"type", "release_control"}});
}

TEST_F(ServerTest, ExpertEpisodeIsRecordedScoredAndReplayable) {
  auto ws = connect();
  ws->send_json({{"type", "reset"}, {"task", "open_drawer"}, {"seed", 11}});
  wait_status(*ws, [](const json& s) { return s["seed"] == 11; });
  ws->send_json({{"type", "start"}, {"driver", "expert"}, {"goal", {{"source", "current"}}}});
  const auto ended = ws->wait_event("episode_ended", seconds(60));
  ASSERT_TRUE(ended);
  EXPECT_EQ((*ended)["reason"], "success") << ended->dump();
  const auto recorded = ws->wait_event("recorded", seconds(30));
  ASSERT_TRUE(recorded);
  const std::string id = (*recorded)["id"];
  ws->send_json({{"type", "release_control"}});

  const json list = get_json("/api/episodes?task=open_drawer&driver=expert");
  bool listed = false;
  for (const json& e : list["episodes"]) listed |= e["id"] == id;
  EXPECT_TRUE(listed) << list.dump();
  // ?instruction= keeps the episodes whose instruction contains the text, in any case
  const auto listed_with = [&](const std::string& instruction) {
    const json found = get_json("/api/episodes?driver=expert&instruction=" + instruction);
    for (const json& e : found["episodes"]) {
      if (e["id"] == id) return true;
    }
    return false;
  };
  EXPECT_TRUE(listed_with("the%20DRAWER"));
  EXPECT_FALSE(listed_with("no%20such%20words"));
  EXPECT_FALSE(listed_with("%25"));  // '%' is a character, not a pattern
  const json detail = get_json("/api/episodes/" + id);
  EXPECT_TRUE(detail["success"].get<bool>());
  EXPECT_EQ(detail["actions"].size(), detail["steps"].get<std::size_t>());
  EXPECT_EQ(detail["proprio"].size(), detail["steps"].get<std::size_t>() + 1);
  const HttpResult frame = get("/api/episodes/" + id + "/frames/wrist/0.jpg");
  EXPECT_EQ(frame.status, 200);
  EXPECT_EQ(frame.content_type, "image/jpeg");
  EXPECT_EQ(get("/api/episodes/" + id + "/frames/wrist/100000.jpg").status, 404);
  EXPECT_EQ(get("/api/episodes/" + id + "/frames/thermal/0.jpg").status, 404);
  EXPECT_EQ(get("/api/episodes/" + id + "/goal.jpg").status, 200);
  const HttpResult video = get("/api/episodes/" + id + "/video");
  EXPECT_EQ(video.status, 200);
  EXPECT_EQ(video.headers.at("accept-ranges"), "bytes");
  ASSERT_GT(video.body.size(), 100u);
  {
    // the live station records the video a person scores from: 320 x 240, three frames a step
    const std::filesystem::path copy = *recordings_ / "served-video.mp4";
    std::ofstream(copy, std::ios::binary) << video.body;
    const DecodedVideo decoded = decode_video(copy);
    EXPECT_EQ(decoded.width, 320);
    EXPECT_EQ(decoded.height, 240);
    EXPECT_TRUE(decoded.same_size);
    EXPECT_EQ(decoded.frames, 1 + 3 * detail["steps"].get<int>());
    // so frame i of the episode is video frame 3 i, at i / control_hz s (how the page steps it)
    EXPECT_DOUBLE_EQ(detail["control_hz"].get<double>(), 5.0);
    std::filesystem::remove(copy);
  }
  // a <video> seeks by byte ranges: a span, an open end, a suffix, and one past the end
  const std::string size = std::to_string(video.body.size());
  auto ranged = [&](const std::string& range) {
    return http_request(kHost, station_->port(), "/api/episodes/" + id + "/video", "GET", "",
                        {{"Range", range}});
  };
  const HttpResult span = ranged("bytes=10-19");
  EXPECT_EQ(span.status, 206);
  EXPECT_EQ(span.body, video.body.substr(10, 10));
  EXPECT_EQ(span.headers.at("content-range"), "bytes 10-19/" + size);
  const HttpResult open_end = ranged("bytes=100-");
  EXPECT_EQ(open_end.status, 206);
  EXPECT_EQ(open_end.body, video.body.substr(100));
  const HttpResult suffix = ranged("bytes=-7");
  EXPECT_EQ(suffix.status, 206);
  EXPECT_EQ(suffix.body, video.body.substr(video.body.size() - 7));
  const HttpResult beyond = ranged("bytes=" + size + "-");
  EXPECT_EQ(beyond.status, 416);
  EXPECT_EQ(beyond.headers.at("content-range"), "bytes */" + size);
  EXPECT_EQ(ranged("bytes=5-2").status, 200) << "a malformed range is ignored";
  EXPECT_EQ(ranged("bytes=0-1,4-5").body, video.body) << "several ranges get the whole body";

  const HttpResult bad_label = http_request(kHost, station_->port(), "/api/episodes/" + id + "/scores",
                                            "POST", R"({"label": "great"})");
  EXPECT_EQ(bad_label.status, 400) << bad_label.body;
  const HttpResult scored = http_request(kHost, station_->port(), "/api/episodes/" + id + "/scores",
                                         "POST", R"({"label": "partial", "note": "slow"})");
  EXPECT_EQ(scored.status, 201) << scored.body;
  const json rescored = get_json("/api/episodes/" + id);
  EXPECT_EQ(rescored["human"]["label"], "partial");
  EXPECT_TRUE(rescored["success"].get<bool>()) << "the human score must not replace the automatic one";
  const json stats = get_json("/api/stats");
  bool counted = false;
  for (const json& s : stats) counted |= s["task"] == "open_drawer" && s["driver"] == "expert" && s["successes"] >= 1;
  EXPECT_TRUE(counted) << stats.dump();
}

TEST_F(ServerTest, TeleopDemoReplaysStateForState) {
  auto ws = connect();
  ws->send_json({{"type", "reset"}, {"task", "open_drawer"}, {"seed", 5}});
  wait_status(*ws, [](const json& s) { return s["seed"] == 5; });
  // a sentence that is no task's: the station asks which task it is, and starts nothing
  ws->send_json({{"type", "start"}, {"driver", "teleop"}, {"instruction", "wiggle the arm"}});
  const auto asked = ws->wait_event("choose_task", seconds(5));
  ASSERT_TRUE(asked);
  EXPECT_EQ((*asked)["instruction"], "wiggle the arm");
  EXPECT_EQ((*asked)["candidates"].size(), 3u) << asked->dump();
  ws->send_json({{"type", "start"}, {"driver", "teleop"}, {"instruction", "wiggle the arm"},
                 {"task", "close_drawer"}});
  const auto started = ws->wait_event("episode_started", seconds(5));
  ASSERT_TRUE(started);
  EXPECT_EQ((*started)["task"], "close_drawer");
  int seq = 100;
  for (const auto& delta : {std::array<double, 3>{0.02, 0, 0}, {0, 0.02, -0.01}, {-0.01, 0, 0.02}}) {
    for (int i = 0; i < 4; ++i) {
      ws->send_json({{"type", "teleop"}, {"seq", ++seq},
                     {"action", {delta[0], delta[1], delta[2], 0, 0, 0.1, i % 2 ? 0.0 : 1.0}}});
      std::this_thread::sleep_for(milliseconds(120));
    }
    std::this_thread::sleep_for(milliseconds(400));  // a pause, which the demo does not record
  }
  ws->send_json({{"type", "save_demo"}});
  const auto ended = ws->wait_event("episode_ended", seconds(10));
  ASSERT_TRUE(ended);
  EXPECT_TRUE((*ended)["saved"].get<bool>());
  const auto recorded = ws->wait_event("recorded", seconds(30));
  ASSERT_TRUE(recorded);
  const std::string id = (*recorded)["id"];
  ws->send_json({{"type", "release_control"}});
  const json detail = get_json("/api/episodes/" + id);
  EXPECT_EQ(detail["kind"], "demo");
  EXPECT_EQ(detail["instruction"], "wiggle the arm");
  EXPECT_EQ(detail["task"], "close_drawer") << "the task the operator chose, not the picker's";
  EXPECT_TRUE(detail["scored"].get<bool>());
  // a control step takes the latest command: on loaded cores (the hq review video renders every
  // substep) several commands fall into one step, so fewer steps than the 12 commands are recorded
  EXPECT_GE(detail["steps"].get<int>(), 3);

  const auto [status, output] = run_command(std::string(STATION_BINARY) + " replay " + id +
                                            " --recordings " + recordings_->string());
  EXPECT_EQ(status, 0) << output;
  EXPECT_NE(output.find("states match"), std::string::npos) << output;
}

TEST_F(ServerTest, AnUnscoredEpisodeIsStoredWithoutAnAutomaticScore) {
  const auto expert_open_drawer_episodes = [&] {
    for (const json& stat : get_json("/api/stats")) {
      if (stat["task"] == "open_drawer" && stat["driver"] == "expert") return stat["episodes"].get<int>();
    }
    return 0;
  };
  const int counted_before = expert_open_drawer_episodes();
  auto ws = connect();
  ws->send_json({{"type", "reset"}, {"task", "open_drawer"}, {"seed", 6}});
  wait_status(*ws, [](const json& s) { return s["seed"] == 6; });
  // the sentence of a task cannot run unscored: it is that task's
  ws->send_json({{"type", "start"}, {"driver", "expert"}, {"instruction", "open the drawer"},
                 {"unscored", true}});
  const auto refused = ws->wait_event("error", seconds(5));
  ASSERT_TRUE(refused);
  EXPECT_NE((*refused)["message"].get<std::string>().find("is the instruction of task 'open_drawer'"),
            std::string::npos) << refused->dump();
  ws->send_json({{"type", "start"}, {"driver", "expert"}, {"instruction", "tidy up a bit"},
                 {"unscored", true}});
  const auto started = ws->wait_event("episode_started", seconds(5));
  ASSERT_TRUE(started);
  EXPECT_FALSE((*started)["scored"].get<bool>());
  // the expert opens the drawer, and nothing scores it: the episode runs to its end
  const auto ended = ws->wait_event("episode_ended", seconds(60));
  ASSERT_TRUE(ended);
  EXPECT_FALSE((*ended)["scored"].get<bool>());
  EXPECT_TRUE((*ended)["success"].is_null()) << ended->dump();
  const auto recorded = ws->wait_event("recorded", seconds(30));
  ASSERT_TRUE(recorded);
  const json detail = get_json("/api/episodes/" + (*recorded)["id"].get<std::string>());
  EXPECT_FALSE(detail["scored"].get<bool>());
  EXPECT_TRUE(detail["success"].is_null());
  EXPECT_TRUE(detail["partial"].is_null());
  EXPECT_TRUE(detail["sub_goals"].empty());
  EXPECT_EQ(detail["instruction"], "tidy up a bit");
  EXPECT_EQ(expert_open_drawer_episodes(), counted_before)
      << "an unscored episode counts in the success rates";
}

TEST_F(ServerTest, StartBeginsFromTheSeedsStartUnlessAskedToStartFromHere) {
  auto ws = connect();
  ws->send_json({{"type", "reset"}, {"task", "open_drawer"}, {"seed", 8}});
  const json fresh = wait_status(*ws, [](const json& s) { return s["seed"] == 8; });
  const auto ee_of = [](const json& s) { return s["ee"].get<std::vector<double>>(); };
  const auto moved_from = [&](const std::vector<double>& a, const std::vector<double>& b) {
    double d = 0;
    for (int i = 0; i < 3; ++i) d += (a[i] - b[i]) * (a[i] - b[i]);
    return std::sqrt(d);
  };
  // a demo that moves the arm, discarded
  ws->send_json({{"type", "start"}, {"driver", "teleop"}});
  ASSERT_TRUE(ws->wait_event("episode_started", seconds(5)));
  for (int i = 0; i < 6; ++i) {
    ws->send_json({{"type", "teleop"}, {"seq", 500 + i}, {"action", {0.02, 0, 0.02, 0, 0, 0, 1}}});
    std::this_thread::sleep_for(milliseconds(150));
  }
  const json moved = wait_status(*ws, [&](const json& s) { return moved_from(ee_of(s), ee_of(fresh)) > 0.02; });
  ws->send_json({{"type", "discard_demo"}});
  ASSERT_TRUE(ws->wait_event("episode_ended", seconds(5)));
  // from here: the arm stays where the demo left it, and the episode says so
  ws->send_json({{"type", "start"}, {"driver", "teleop"}, {"from", "here"}});
  const auto here = ws->wait_event("episode_started", seconds(5));
  ASSERT_TRUE(here);
  EXPECT_TRUE((*here)["from_here"].get<bool>());
  const json at_here = wait_status(*ws, [](const json& s) { return !s["episode"].is_null(); });
  EXPECT_GT(moved_from(ee_of(at_here), ee_of(fresh)), 0.02);
  ws->send_json({{"type", "discard_demo"}});
  ASSERT_TRUE(ws->wait_event("episode_ended", seconds(5)));
  // by default: the seed's start again; a goal of the current view is the view before that
  // reset, with the arm where the last demo left it
  ws->send_json({{"type", "start"}, {"driver", "teleop"}, {"goal", {{"source", "current"}}}});
  const auto again = ws->wait_event("episode_started", seconds(5));
  ASSERT_TRUE(again);
  EXPECT_FALSE((*again)["from_here"].get<bool>());
  EXPECT_EQ((*again)["seed"], 8);
  const json at_start = wait_status(*ws, [](const json& s) { return !s["episode"].is_null(); });
  EXPECT_LT(moved_from(ee_of(at_start), ee_of(fresh)), 1e-6)
      << "moved " << moved_from(ee_of(moved), ee_of(fresh)) << " m, then started at "
      << at_start["ee"].dump() << " against " << fresh["ee"].dump();
  ws->send_json({{"type", "save_demo"}});
  ASSERT_TRUE(ws->wait_event("episode_ended", seconds(5)));
  const auto recorded = ws->wait_event("recorded", seconds(30));
  ASSERT_TRUE(recorded);
  const std::string id = (*recorded)["id"];
  const auto decoded = [&](const std::string& target) {
    const HttpResult image = get(target);
    EXPECT_EQ(image.status, 200) << target;
    return cv::imdecode(std::vector<std::uint8_t>(image.body.begin(), image.body.end()),
                        cv::IMREAD_COLOR);
  };
  const cv::Mat goal = decoded("/api/episodes/" + id + "/goal.jpg");
  const cv::Mat first = decoded("/api/episodes/" + id + "/frames/over_shoulder/0.jpg");
  ASSERT_EQ(goal.size(), first.size());
  cv::Mat difference;
  cv::absdiff(goal, first, difference);
  EXPECT_GT(cv::mean(difference)[0], 1.0) << "the goal is the reset's view, not the one before it";
  // a bad "from" is named
  ws->send_json({{"type", "start"}, {"driver", "teleop"}, {"from", "yesterday"}});
  const auto bad = ws->wait_event("error", seconds(5));
  ASSERT_TRUE(bad);
  EXPECT_NE((*bad)["message"].get<std::string>().find("'from' must be reset or here"), std::string::npos);
}

TEST_F(ServerTest, GoalGalleryHasTaskGoalImages) {
  const json gallery = get_json("/api/goals?scene=drawer");
  ASSERT_FALSE(gallery.empty());
  const std::string url = gallery[0]["url"];
  const HttpResult image = get(url);
  ASSERT_EQ(image.status, 200) << image.body;
  const std::vector<std::uint8_t> bytes(image.body.begin(), image.body.end());
  const cv::Mat decoded = cv::imdecode(bytes, cv::IMREAD_COLOR);
  EXPECT_EQ(decoded.cols, 256);
  EXPECT_EQ(get("/api/goals/drawer/juggle.jpg").status, 404);
}

}  // namespace
}  // namespace tra::station

namespace tra::station {
namespace {

TEST(ServerTokenTest, OnlyATokenHolderMayControlOrScore) {
  const auto recordings = fresh_dir("server-token");
  StationProcess station(STATION_BINARY, {"--scene", "drawer", "--recordings", recordings.string(),
                                          "--stream-size", "160x120", "--token", "s3cret"});
  WsClient watcher("127.0.0.1", station.port());
  const auto welcome = watcher.wait_event("welcome", std::chrono::seconds(5));
  ASSERT_TRUE(welcome);
  EXPECT_TRUE((*welcome)["token_required"].get<bool>());
  watcher.send_json({{"type", "teleop"}, {"action", {0.01, 0, 0, 0, 0, 0, 1}}});
  auto error = watcher.wait_event("error", std::chrono::seconds(5));
  ASSERT_TRUE(error);
  EXPECT_NE((*error)["message"].get<std::string>().find("needs a token"), std::string::npos);
  watcher.send_json({{"type", "hello"}, {"token", "guess"}});
  error = watcher.wait_event("error", std::chrono::seconds(5));
  ASSERT_TRUE(error);
  EXPECT_NE((*error)["message"].get<std::string>().find("wrong token"), std::string::npos);

  WsClient operator_client("127.0.0.1", station.port());
  operator_client.send_json({{"type", "hello"}, {"token", "s3cret"}, {"name", "alice"}});
  operator_client.send_json({{"type", "take_control"}});
  std::optional<nlohmann::json> control;
  do {
    control = operator_client.wait_event("control", std::chrono::seconds(5));
  } while (control && !(*control)["you"].get<bool>());
  ASSERT_TRUE(control) << "the token holder did not get the control lock";

  const HttpResult anonymous = http_request("127.0.0.1", station.port(), "/api/episodes/x/scores",
                                            "POST", R"({"label": "fail"})");
  EXPECT_EQ(anonymous.status, 403) << anonymous.body;
  const HttpResult with_token = http_request("127.0.0.1", station.port(), "/api/episodes/x/scores",
                                             "POST", R"({"label": "fail"})",
                                             {{"Authorization", "Bearer s3cret"}});
  EXPECT_EQ(with_token.status, 404) << with_token.body;  // allowed, but there is no episode x
  std::filesystem::remove_all(recordings);
}

}  // namespace
}  // namespace tra::station
