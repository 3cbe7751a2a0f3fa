// The DDS bridge against a real `station serve --dds`, with `station dds-echo` and `station
// dds-send` as the separate peer processes, all inside a network namespace that has only
// loopback (made by this test before it starts anything).

#include <errno.h>
#include <ifaddrs.h>
#include <net/if.h>
#include <sched.h>
#include <signal.h>
#include <spawn.h>
#include <sys/ioctl.h>
#include <sys/socket.h>
#include <sys/wait.h>
#include <unistd.h>

#include <gtest/gtest.h>

#include <chrono>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <future>
#include <set>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include <nlohmann/json.hpp>

#include "base/station_process.h"
#include "net/ws_client.h"

extern char** environ;

namespace tra::station {
namespace {

using nlohmann::json;
using namespace std::chrono_literals;

const std::string kStation = STATION_BINARY;
const std::string kDomain = "17";

// Moves this process (and so everything it starts) into a network namespace of its own and
// brings its loopback up: nothing the test starts can reach or be reached from outside.
class LoopbackOnlyNetwork : public ::testing::Environment {
 public:
  void SetUp() override {
    // as root a network namespace alone; unprivileged, a user namespace grants it
    if (unshare(CLONE_NEWNET) != 0 && unshare(CLONE_NEWUSER | CLONE_NEWNET) != 0) {
      FAIL() << "cannot make a network namespace: " << std::strerror(errno);
    }
    const int fd = socket(AF_INET, SOCK_DGRAM, 0);
    ASSERT_GE(fd, 0) << std::strerror(errno);
    ifreq request{};
    std::strncpy(request.ifr_name, "lo", IFNAMSIZ - 1);
    ASSERT_EQ(ioctl(fd, SIOCGIFFLAGS, &request), 0) << std::strerror(errno);
    request.ifr_flags = static_cast<short>(request.ifr_flags | IFF_UP | IFF_RUNNING);
    ASSERT_EQ(ioctl(fd, SIOCSIFFLAGS, &request), 0) << "cannot bring lo up: " << std::strerror(errno);
    close(fd);
  }
};

const auto* const kNetwork = ::testing::AddGlobalTestEnvironment(new LoopbackOnlyNetwork);

std::set<std::string> interfaces() {
  std::set<std::string> names;
  ifaddrs* list = nullptr;
  if (getifaddrs(&list) != 0) return names;
  for (const ifaddrs* a = list; a; a = a->ifa_next) names.insert(a->ifa_name);
  freeifaddrs(list);
  return names;
}

std::string dds_command(const std::string& words) {
  return kStation + " " + words + " --dds-domain " + kDomain;
}

// The JSON lines `station dds-echo TOPIC --count N` printed (it fails the test when fewer came).
std::vector<json> echo(const std::string& topic, int count, int timeout_s = 30) {
  const auto [status, output] = run_command(dds_command("dds-echo " + topic + " --count " + std::to_string(count) +
                                                        " --timeout " + std::to_string(timeout_s)));
  EXPECT_EQ(status, 0) << output;
  std::vector<json> lines;
  std::istringstream in(output);
  for (std::string line; std::getline(in, line);) {
    const json j = json::parse(line, nullptr, false);
    if (j.is_object() && j.contains("sample")) lines.push_back(j);
  }
  EXPECT_EQ(static_cast<int>(lines.size()), count) << output;
  return lines;
}

// Samples per second over the lines after the first `skip` (discovery and the first burst).
double rate_of(const std::vector<json>& lines, std::size_t skip) {
  if (lines.size() < skip + 2) return 0.0;
  const double first = lines[skip]["received_ms"].get<double>();
  const double last = lines.back()["received_ms"].get<double>();
  return static_cast<double>(lines.size() - skip - 1) / ((last - first) / 1000.0);
}

double ee_x() {
  const std::vector<json> pose = echo("rt/ee_pose", 1);
  return pose.empty() ? NAN : pose[0]["sample"]["pose"]["position"]["x"].get<double>();
}

// A peer process (dds-echo, dds-send) that runs until killed.
class Peer {
 public:
  /// Runs `station WORDS` on the test's domain, its stdout into `out`.
  Peer(const std::string& words, const std::filesystem::path& out) {
    const std::string command = dds_command(words) + " >" + out.string() + " 2>/dev/null";
    std::vector<std::string> argv_words = {"/bin/sh", "-c", "exec " + command};
    std::vector<char*> argv;
    for (std::string& w : argv_words) argv.push_back(w.data());
    argv.push_back(nullptr);
    if (posix_spawn(&pid_, "/bin/sh", nullptr, nullptr, argv.data(), environ) != 0) pid_ = -1;
  }
  ~Peer() { kill_hard(); }
  Peer(const Peer&) = delete;
  Peer& operator=(const Peer&) = delete;
  bool alive() const { return pid_ > 0 && waitpid(pid_, nullptr, WNOHANG) == 0; }
  void kill_hard() { kill_and_reap(pid_); }

 private:
  pid_t pid_ = -1;
};

class DdsTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    station_ = new StationProcess(kStation, {"--dds", "--dds-domain", kDomain, "--recordings",
                                             fresh_dir("dds").string(), "--speed", "2"});
  }
  static void TearDownTestSuite() {
    delete station_;
    station_ = nullptr;
  }
  static std::uint16_t port() { return station_->port(); }

  // Whether a browser viewer gets the control lock within `within`.
  static bool browser_takes_control(WsClient& viewer, std::chrono::milliseconds within) {
    const auto deadline = std::chrono::steady_clock::now() + within;
    while (std::chrono::steady_clock::now() < deadline) {
      viewer.send_json({{"type", "take_control"}});
      if (viewer.wait_event_until("control", [](const json& e) { return e.value("you", false); }, 500ms)) {
        return true;
      }
    }
    return false;
  }

  static StationProcess* station_;
};

StationProcess* DdsTest::station_ = nullptr;

TEST_F(DdsTest, RunsInANetworkNamespaceWithOnlyLoopback) {
  EXPECT_EQ(interfaces(), std::set<std::string>{"lo"});
  EXPECT_NE(station_->output().find("DDS on domain " + kDomain + " (interface lo)"), std::string::npos)
      << station_->output();
}

TEST_F(DdsTest, ASubscriberProcessGetsJointStatesAndImagesAtThePublishedRate) {
  const std::vector<json> joints = echo("rt/joint_states", 70);
  ASSERT_EQ(joints.size(), 70u);
  const json& first = joints[0]["sample"];
  EXPECT_EQ(first["name"], json({"waist", "shoulder", "elbow", "forearm_roll", "wrist_angle", "wrist_rotate",
                                 "left_finger", "right_finger"}));
  EXPECT_EQ(first["position"].size(), 8u);
  EXPECT_GT(first["header"]["stamp"]["sec"].get<long long>(), 1'700'000'000) << "a wall-clock stamp";
  const double joint_rate = rate_of(joints, 10);
  std::printf("joint states: %.1f Hz (published at 30)\n", joint_rate);
  EXPECT_GT(joint_rate, 20.0);
  EXPECT_LT(joint_rate, 40.0);

  const std::vector<json> images = echo("rt/camera/over_shoulder/image_raw", 16);
  ASSERT_EQ(images.size(), 16u);
  const json& image = images[0]["sample"];
  EXPECT_EQ(image["width"], 128);
  EXPECT_EQ(image["height"], 128);
  EXPECT_EQ(image["encoding"], "rgb8");
  EXPECT_EQ(image["step"], 3 * 128);
  EXPECT_EQ(image["data_bytes"], 3 * 128 * 128);
  EXPECT_EQ(image["header"]["frame_id"], "over_shoulder");
  EXPECT_GT(image["data_mean"].get<double>(), 20.0) << "a rendered scene, not a black frame";
  const double image_rate = rate_of(images, 3);
  std::printf("over_shoulder images: %.1f Hz (published at 10)\n", image_rate);
  EXPECT_GT(image_rate, 6.0);
  EXPECT_LT(image_rate, 14.0);

  const std::vector<json> wrist = echo("rt/camera/wrist/image_raw", 2);
  ASSERT_EQ(wrist.size(), 2u);
  EXPECT_EQ(wrist[0]["sample"]["header"]["frame_id"], "wrist");
}

TEST_F(DdsTest, APublisherProcessDrivesTheArmUnderTheBrowsersControlLock) {
  WsClient browser("127.0.0.1", port());
  ASSERT_TRUE(browser_takes_control(browser, 5s));
  const double held_x = ee_x();
  auto [status, output] = run_command(dds_command("dds-send rt/cmd_vel '{\"linear\": {\"x\": 0.05}}' --count 15 --rate 10"));
  ASSERT_EQ(status, 0) << output;
  const double still_x = ee_x();
  EXPECT_NEAR(still_x, held_x, 0.002) << "the browser holds the lock: DDS commands are refused";

  browser.send_json({{"type", "release_control"}});
  std::tie(status, output) = run_command(dds_command("dds-send rt/cmd_vel '{\"linear\": {\"x\": 0.05}}' --count 15 --rate 10"));
  ASSERT_EQ(status, 0) << output;
  std::this_thread::sleep_for(500ms);
  const double driven_x = ee_x();
  std::printf("end-effector x: %.3f held, %.3f after 1.5 s of 0.05 m/s\n", still_x, driven_x);
  EXPECT_GT(driven_x - still_x, 0.03) << "1.5 s of 0.05 m/s (sim time runs at twice real time here)";

  // the gripper topic closes the gripper
  std::tie(status, output) = run_command(dds_command("dds-send rt/gripper_command '{\"data\": 0}' --count 5 --rate 10"));
  ASSERT_EQ(status, 0) << output;
  std::this_thread::sleep_for(1500ms);
  const std::vector<json> joints = echo("rt/joint_states", 1);
  ASSERT_EQ(joints.size(), 1u);
  EXPECT_LT(joints[0]["sample"]["position"][6].get<double>(), 0.03) << "left finger (0.037 open)";

  // with the DDS publisher silent, the lock goes back and the browser can take it again
  EXPECT_TRUE(browser_takes_control(browser, 5s));
  browser.send_json({{"type", "release_control"}});
}

TEST_F(DdsTest, EpisodeEventsArriveOnTheirTopic) {
  auto events = std::async(std::launch::async, [] { return echo("rt/station/episode_events", 2); });
  // the subscriber must have joined first: the events are not kept for late joiners
  const auto deadline = std::chrono::steady_clock::now() + 30s;
  while (std::chrono::steady_clock::now() < deadline &&
         json::parse(http_request("127.0.0.1", port(), "/api/health").body)["dds"]["readers"]["events"] == 0) {
    std::this_thread::sleep_for(100ms);
  }
  WsClient browser("127.0.0.1", port());
  ASSERT_TRUE(browser_takes_control(browser, 5s));
  browser.send_json({{"type", "start"}, {"driver", "expert"}});
  ASSERT_TRUE(browser.wait_event("episode_started", 10s));
  browser.send_json({{"type", "stop"}});
  const std::vector<json> lines = events.get();
  ASSERT_EQ(lines.size(), 2u);
  EXPECT_EQ(lines[0]["sample"]["type"], "episode_started");
  EXPECT_EQ(lines[0]["sample"]["driver"], "expert");
  EXPECT_EQ(lines[1]["sample"]["type"], "episode_ended");
  EXPECT_EQ(lines[1]["sample"]["reason"], "stopped");
  EXPECT_EQ(json::parse(lines[1]["sample"]["json"].get<std::string>())["type"], "episode_ended");
  browser.send_json({{"type", "release_control"}});
}

TEST_F(DdsTest, KilledPeersLeaveTheStationServing) {
  const std::filesystem::path dir = fresh_dir("dds-peers");
  const auto forwarded = [&] {
    return json::parse(http_request("127.0.0.1", port(), "/api/health").body)["dds"]["commands"]["forwarded"].get<long long>();
  };
  const long long forwarded_before = forwarded();
  const auto bytes = [](const std::filesystem::path& file) {  // 0 until the shell has made it
    std::error_code error;
    const auto size = std::filesystem::file_size(file, error);
    return error ? std::uintmax_t{0} : size;
  };
  {
    Peer images("dds-echo rt/camera/over_shoulder/image_raw", dir / "images.jsonl");
    Peer driver("dds-send rt/cmd_vel '{\"angular\": {\"z\": 0.2}}' --count 0 --rate 20", dir / "driver.out");
    // both peers at work (a loaded machine takes seconds to start them and match), then killed
    const auto deadline = std::chrono::steady_clock::now() + 30s;
    while (std::chrono::steady_clock::now() < deadline &&
           (bytes(dir / "images.jsonl") == 0 || forwarded() == forwarded_before)) {
      std::this_thread::sleep_for(200ms);
    }
    ASSERT_GT(bytes(dir / "images.jsonl"), 0u) << "the subscriber got images";
    ASSERT_GT(forwarded(), forwarded_before) << "the publisher drove the arm";
    ASSERT_TRUE(images.alive());
    ASSERT_TRUE(driver.alive());
    images.kill_hard();
    driver.kill_hard();
  }
  EXPECT_TRUE(station_->alive());
  const HttpResult health = http_request("127.0.0.1", port(), "/api/health");
  EXPECT_EQ(health.status, 200) << health.body;
  const json dds = json::parse(health.body)["dds"];
  EXPECT_EQ(dds["domain"], std::stoi(kDomain)) << health.body;
  EXPECT_EQ(dds["interface"], "lo");
  EXPECT_GT(dds["published"]["joint_states"].get<long long>(), 0);
  EXPECT_EQ(echo("rt/joint_states", 5).size(), 5u) << "a new subscriber is served";
  WsClient browser("127.0.0.1", port());
  EXPECT_TRUE(browser_takes_control(browser, 5s)) << "the killed publisher's lock is released";
}

}  // namespace
}  // namespace tra::station
