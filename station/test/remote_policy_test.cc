// Remote policies for real: `station policy-serve` serving a tiny checkpoint on loopback, a
// `station serve --remote-policy` driven by it (the actions recorded are the in-process policy's
// bit for bit), and servers that hang, answer garbage or die mid-episode, each ending its
// episode with an error that names it, the episode recorded and the station serving on.

#include <arpa/inet.h>
#include <netinet/in.h>
#include <sys/socket.h>
#include <unistd.h>

#include <gtest/gtest.h>

#include <atomic>
#include <chrono>
#include <filesystem>
#include <fstream>
#include <functional>
#include <iterator>
#include <map>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include <boost/asio.hpp>
#include <boost/beast.hpp>
#include <nlohmann/json.hpp>

#include "base/station_process.h"
#include "eval/runner.h"
#include "eval_rows.h"
#include "net/ws_client.h"
#include "policies/remote_policy.h"
#include "policy/policy.h"
#include "sim/episodes/episode.h"
#include "sim/episodes/episode_file.h"
#include "sim/episodes/object_state.h"
#include "sim/tasks/expert.h"

namespace tra::station {
namespace {

namespace fs = std::filesystem;
namespace asio = boost::asio;
namespace beast = boost::beast;
namespace http = beast::http;
using nlohmann::json;
using std::chrono::milliseconds;
using std::chrono::seconds;

// A policy server that misbehaves on /query and /act (it answers /reset): "hang" never answers,
// "garbage" answers HTML, "short" an action of two numbers, "gripper" and "huge" a gripper of
// 2.0 and 1e308, "overflow" a json_numpy array whose size wraps round to 0 bytes, "cut" a page
// whose 200th byte falls inside a character; "reset-hang" hangs on /reset too.
class BadServer {
 public:
  explicit BadServer(std::string mode) : mode_(std::move(mode)), acceptor_(io_, {asio::ip::make_address("127.0.0.1"), 0}) {
    thread_ = std::thread([this] { serve(); });
  }
  ~BadServer() {
    stopping_ = true;
    {  // a blocking accept does not see the acceptor close: wake it with a connection
      asio::ip::tcp::socket wake(io_);
      beast::error_code ignored;
      wake.connect({asio::ip::make_address("127.0.0.1"), port()}, ignored);
    }
    thread_.join();
    for (std::thread& t : handlers_) t.join();
  }
  std::uint16_t port() const { return acceptor_.local_endpoint().port(); }

 private:
  void serve() {
    while (!stopping_) {
      beast::error_code error;
      asio::ip::tcp::socket socket(io_);
      acceptor_.accept(socket, error);
      if (error || stopping_) return;
      handlers_.emplace_back([this, socket = std::move(socket)]() mutable { answer(std::move(socket)); });
    }
  }
  void answer(asio::ip::tcp::socket socket) {
    beast::flat_buffer buffer;
    http::request<http::string_body> request;
    beast::error_code error;
    http::read(socket, buffer, request, error);
    if (error) return;
    http::response<http::string_body> response{http::status::ok, 11};
    response.set(http::field::content_type, "application/json");
    if (request.target() == "/reset" && mode_ != "reset-hang") {
      response.body() = R"({"ok": true})";
    } else if (mode_ == "hang" || mode_ == "reset-hang") {
      while (!stopping_) std::this_thread::sleep_for(milliseconds(50));
      return;
    } else if (mode_ == "garbage") {
      response.set(http::field::content_type, "text/html");
      response.body() = "<html>502 upstream</html>";
    } else if (mode_ == "gripper") {
      response.body() = R"({"action": [0.01, 0, 0, 0, 0, 0, 2.0]})";
    } else if (mode_ == "huge") {
      response.body() = R"({"action": [0.01, 0, 0, 0, 0, 0, 1e308]})";
    } else if (mode_ == "cut") {
      response.set(http::field::content_type, "text/html");
      response.body() = std::string(199, 'a') + "\xC3\xA9\xC3\xA9 upstream";
    } else if (mode_ == "overflow") {
      response.body() =
          R"({"action": {"__numpy__": "", "dtype": "<f4", "shape": [2305843009213693952]}})";
    } else {
      response.body() = R"({"action": [0.1, 0.2]})";
    }
    response.prepare_payload();
    http::write(socket, response, error);
  }

  std::string mode_;
  asio::io_context io_;
  asio::ip::tcp::acceptor acceptor_;
  std::atomic<bool> stopping_{false};
  std::vector<std::thread> handlers_;  // the accepting thread's only
  std::thread thread_;
};

class RemotePolicyTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    dir_ = new fs::path(fresh_dir("remote-policy"));
    const std::string station = STATION_BINARY;
    const std::string demos = (*dir_ / "demos").string();
    const auto [demos_status, demos_output] = run_command(
        station + " demos --scene drawer --tasks training --episodes-per-task 2 --no-frames --out " + demos);
    ASSERT_EQ(demos_status, 0) << demos_output;
    const auto [status, output] = run_command(
        station + " train --method tra --data " + demos + " --steps 100 --batch 32 --warmup 0 " +
        "--log-every 50 --threads 1 --out " + checkpoint());
    ASSERT_EQ(status, 0) << output;
  }
  static void TearDownTestSuite() {
    fs::remove_all(*dir_);
    delete dir_;
  }
  static std::string checkpoint() { return (*dir_ / "tiny-tra.pt").string(); }

  // the first event of `type`, keeping every error event seen on the way
  static std::optional<json> wait(WsClient& ws, const std::string& type, seconds timeout,
                                  std::vector<json>* errors = nullptr) {
    const auto deadline = std::chrono::steady_clock::now() + timeout;
    while (std::chrono::steady_clock::now() < deadline) {
      const auto m = ws.read(milliseconds(500));
      if (!m || m->binary) continue;
      const json event = json::parse(m->data);
      if (errors && event["type"] == "error") errors->push_back(event);
      if (event["type"] == type) return event;
    }
    return std::nullopt;
  }

  static fs::path* dir_;
};
fs::path* RemotePolicyTest::dir_ = nullptr;

TEST_F(RemotePolicyTest, ThroughPolicyServeTheStationActsAsTheInProcessPolicyBitForBit) {
  StationProcess server(STATION_BINARY, {}, {"policy-serve", checkpoint()});
  const std::string url = "http://127.0.0.1:" + std::to_string(server.port());
  const HttpResult info = http_request("127.0.0.1", server.port(), "/info");
  ASSERT_EQ(info.status, 200) << info.body;
  EXPECT_EQ(json::parse(info.body)["id"], "tiny-tra");

  const fs::path recordings = *dir_ / "recordings";
  StationProcess station(STATION_BINARY,
                         {"--scene", "drawer", "--recordings", recordings.string(), "--stream-size", "160x120",
                          "--speed", "4", "--remote-policy", "octo:" + url + ",name=octo-tiny",
                          "--remote-policy", "openvla:" + url + ",name=vla-tiny"});
  const json listed = json::parse(http_request("127.0.0.1", station.port(), "/api/policies").body);
  ASSERT_EQ(listed.size(), 2u) << listed.dump();
  EXPECT_EQ(listed[0]["method"], "remote:octo");
  EXPECT_EQ(listed[1]["conditionings"], json({"language"}));

  policy::set_torch_threads(1);  // as policy-serve runs it
  const auto in_process = policy::Policy::load(checkpoint(), "drawer");
  WsClient ws("127.0.0.1", station.port());
  for (const auto& [name, conditioning] : {std::pair{"octo-tiny", "language"}, std::pair{"vla-tiny", "language"},
                                           std::pair{"octo-tiny", "goal"}}) {
    ws.send_json({{"type", "reset"}, {"task", "open_drawer"}, {"seed", 51}});
    ws.send_json({{"type", "start"}, {"driver", "policy"}, {"policy", name}, {"conditioning", conditioning},
                  {"goal_task", conditioning == std::string("goal") ? json("open_drawer") : json(nullptr)}});
    std::vector<json> errors;
    const auto recorded = wait(ws, "recorded", seconds(120), &errors);
    ASSERT_TRUE(recorded) << name << " " << conditioning << ": not recorded; errors: " << json(errors).dump();
    EXPECT_TRUE(errors.empty()) << json(errors).dump();
    const sim::EpisodeRecord record =
        sim::read_episode_file(recordings / ((*recorded)["id"].get<std::string>() + ".h5"));
    EXPECT_EQ(record.summary.driver, std::string("remote:") + name);
    ASSERT_GT(record.actions.size(), 0u);
    if (conditioning == std::string("goal")) {
      sim::World goal(sim::load_scene("drawer"));
      const sim::Task task = sim::find_task(goal.scene(), "open_drawer");
      sim::run_expert_episode(goal, task, 51, /*record=*/false);
      in_process->condition_on_goal(goal);
    } else {
      in_process->condition_on_instruction(sim::find_task(sim::load_scene("drawer"), "open_drawer").instruction);
    }
    sim::World replica(sim::load_scene("drawer"));
    for (std::size_t t = 0; t < record.actions.size(); ++t) {
      replica.restore_state(record.states[t]);
      const sim::Action chosen = in_process->act(replica);
      for (int i = 0; i < 7; ++i) {
        ASSERT_EQ(chosen[i], record.actions[t][i]) << name << " " << conditioning << ": step " << t << ", action[" << i << "]";
      }
    }
  }
}

TEST_F(RemotePolicyTest, PolicyServeKeepsOneConditioningPerSession) {
  StationProcess server(STATION_BINARY, {}, {"policy-serve", checkpoint()});
  const auto post = [&](const std::string& target, const json& body) {
    return http_request("127.0.0.1", server.port(), target, "POST", body.dump(), {{"Content-Type", "application/json"}});
  };
  const json info = json::parse(http_request("127.0.0.1", server.port(), "/info").body);
  EXPECT_EQ(info["sessions"], true) << info.dump();

  const sim::Scene scene = sim::load_scene("drawer");
  const std::string open = sim::find_task(scene, "open_drawer").instruction;
  const std::string close = sim::find_task(scene, "close_drawer").instruction;
  sim::World world(scene);
  world.reset(53);
  const sim::Proprio proprio = world.proprio();
  const json observation = {{"proprio", std::vector<double>(proprio.begin(), proprio.end())},
                            {"object_state", sim::object_state(world)}};
  policy::set_torch_threads(1);
  const auto expected = [&](const std::string& instruction) {
    const auto in_process = policy::Policy::load(checkpoint(), "drawer");
    in_process->condition_on_instruction(instruction);
    const sim::Action a = in_process->act(world);
    return json(std::vector<double>(a.begin(), a.end()));
  };
  const json open_action = expected(open), close_action = expected(close);
  ASSERT_NE(open_action, close_action) << "the two instructions must ask for different actions";

  // two clients conditioned in turn, then each asking: each gets its own conditioning's action
  ASSERT_EQ(post("/reset", {{"session", "worker-0"}, {"instruction", open}}).status, 200);
  ASSERT_EQ(post("/reset", {{"session", "worker-1"}, {"instruction", close}}).status, 200);
  for (const auto& [session, wanted] : {std::pair{"worker-0", &open_action}, std::pair{"worker-1", &close_action},
                                        std::pair{"worker-0", &open_action}}) {
    json body = observation;
    body["session"] = session;
    const HttpResult answer = post("/query", body);
    ASSERT_EQ(answer.status, 200) << answer.body;
    EXPECT_EQ(json::parse(answer.body)["action"], *wanted) << session;
  }
  // a client that names no session has the default one, not conditioned yet
  const HttpResult unconditioned = post("/query", observation);
  EXPECT_EQ(unconditioned.status, 400);
  EXPECT_NE(unconditioned.body.find("not conditioned yet"), std::string::npos) << unconditioned.body;
  const HttpResult bad = post("/reset", {{"session", 7}, {"instruction", open}});
  EXPECT_EQ(bad.status, 400);
  EXPECT_NE(bad.body.find("'session' must be a string"), std::string::npos) << bad.body;
}

TEST_F(RemotePolicyTest, AServerThatHangsAnswersGarbageOrDiesEndsTheEpisodeRecordedAndTheStationServesOn) {
  BadServer hangs("hang"), garbage("garbage"), short_action("short");
  auto dying = std::make_unique<StationProcess>(STATION_BINARY, std::vector<std::string>{},
                                                std::vector<std::string>{"policy-serve", checkpoint()});
  const auto spec = [](const char* protocol, std::uint16_t port, const char* name) {
    return std::string(protocol) + ":http://127.0.0.1:" + std::to_string(port) + ",name=" + name +
           ",timeout=1,retries=1";
  };
  const fs::path recordings = *dir_ / "bad-recordings";
  StationProcess station(STATION_BINARY,
                         {"--scene", "drawer", "--recordings", recordings.string(), "--stream-size", "160x120",
                          "--speed", "4", "--remote-policy", spec("octo", hangs.port(), "hangs"),
                          "--remote-policy", spec("openvla", garbage.port(), "garbage"),
                          "--remote-policy", spec("octo", short_action.port(), "short"),
                          "--remote-policy", spec("octo", dying->port(), "dies")});
  WsClient ws("127.0.0.1", station.port());
  for (const auto& [name, wanted] :
       std::vector<std::pair<std::string, std::string>>{
           {"hangs", "remote policy 'hangs' (http://127.0.0.1:" + std::to_string(hangs.port()) + "): /query failed 2 times"},
           {"garbage", "answered /act with what is not JSON: <html>502 upstream</html>"},
           {"short", "answered an action of 2 numbers, not 7"},
           {"dies", "remote policy 'dies'"}}) {
    ws.send_json({{"type", "reset"}, {"task", "open_drawer"}, {"seed", 52}});
    ws.send_json({{"type", "start"}, {"driver", "policy"}, {"policy", name}, {"conditioning", "language"}});
    ASSERT_TRUE(wait(ws, "episode_started", seconds(30))) << name;
    if (name == "dies") {
      std::this_thread::sleep_for(milliseconds(1500));  // a few steps, then the server is gone
      dying->kill_hard();
    }
    std::vector<json> errors;
    const auto ended = wait(ws, "episode_ended", seconds(60), &errors);
    ASSERT_TRUE(ended) << name << ": the episode did not end";
    EXPECT_EQ((*ended)["reason"], "error") << ended->dump();
    const std::string error = (*ended)["error"];
    EXPECT_NE(error.find(wanted), std::string::npos) << name << ": " << error;
    ASSERT_FALSE(errors.empty()) << name << ": no error event";
    EXPECT_EQ(errors.front()["message"], error);
    const auto recorded = wait(ws, "recorded", seconds(30));
    ASSERT_TRUE(recorded) << name << ": the failed episode was not recorded";
    const sim::EpisodeSummary summary =
        sim::read_episode_summary(recordings / ((*recorded)["id"].get<std::string>() + ".h5"));
    EXPECT_EQ(summary.driver, "remote:" + name);
    EXPECT_EQ(summary.error.value_or(""), error);
    if (name == "dies") {
      EXPECT_GT(summary.steps, 0) << "it died mid-episode";
    }
    EXPECT_EQ(http_request("127.0.0.1", station.port(), "/api/health").status, 200);
    EXPECT_TRUE(station.alive());
  }
}

// A listening socket that never accepts, its accept queue full: a connect to it is never
// answered (the kernel drops the SYN), as with a server that is overloaded or wedged.
class FullAcceptQueue {
 public:
  FullAcceptQueue() : fd_(::socket(AF_INET, SOCK_STREAM, 0)) {
    sockaddr_in address{};
    address.sin_family = AF_INET;
    address.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
    socklen_t length = sizeof address;
    EXPECT_EQ(::bind(fd_, reinterpret_cast<sockaddr*>(&address), sizeof address), 0);
    EXPECT_EQ(::listen(fd_, 0), 0);
    EXPECT_EQ(::getsockname(fd_, reinterpret_cast<sockaddr*>(&address), &length), 0);
    port_ = ntohs(address.sin_port);
    // fill the queue: these complete their handshakes and are never accepted
    for (int i = 0; i < 4; ++i) {
      const int c = ::socket(AF_INET, SOCK_STREAM | SOCK_NONBLOCK, 0);
      ::connect(c, reinterpret_cast<sockaddr*>(&address), sizeof address);
      fillers_.push_back(c);
    }
    std::this_thread::sleep_for(milliseconds(200));
  }
  ~FullAcceptQueue() {
    for (const int c : fillers_) ::close(c);
    ::close(fd_);
  }
  std::uint16_t port() const { return port_; }

 private:
  int fd_;
  std::uint16_t port_ = 0;
  std::vector<int> fillers_;
};

// binary frames a viewer gets in `seconds`
int frames_in(WsClient& ws, double seconds_) {
  int frames = 0;
  const auto end = std::chrono::steady_clock::now() + std::chrono::duration<double>(seconds_);
  while (std::chrono::steady_clock::now() < end) {
    const auto m = ws.read(milliseconds(200));
    if (m && m->binary) ++frames;
  }
  return frames;
}

TEST_F(RemotePolicyTest, OutOfRangeAndOverflowingAnswersEndTheEpisodeWithAClearError) {
  BadServer gripper("gripper"), huge("huge"), overflow("overflow"), cut("cut");
  const auto spec = [](std::uint16_t port, const char* name) {
    return "octo:http://127.0.0.1:" + std::to_string(port) + ",name=" + name +
           ",timeout=2,retries=0";
  };
  const fs::path recordings = *dir_ / "range-recordings";
  StationProcess station(
      STATION_BINARY,
      {"--scene", "drawer", "--recordings", recordings.string(), "--stream-size", "160x120",
       "--remote-policy", spec(gripper.port(), "gripper"), "--remote-policy",
       spec(huge.port(), "huge"), "--remote-policy", spec(overflow.port(), "overflow"),
       "--remote-policy", spec(cut.port(), "cut")});
  WsClient ws("127.0.0.1", station.port());
  for (const auto& [name, wanted] : std::vector<std::pair<std::string, std::string>>{
           {"gripper", "answered a gripper command of 2.0, outside [0, 1]"},
           {"huge", "answered a gripper command of 1e+308, outside [0, 1]"},
           {"overflow", "an array of at most 67108864 elements"},
           // an excerpt cut inside a character is recorded as it is, not as a future's error
           {"cut", "answered /query with what is not JSON: " + std::string(199, 'a') + "..."}}) {
    ws.send_json(
        {{"type", "start"}, {"driver", "policy"}, {"policy", name}, {"conditioning", "language"}});
    ASSERT_TRUE(wait(ws, "episode_started", seconds(20))) << name;
    const auto ended = wait(ws, "episode_ended", seconds(20));
    ASSERT_TRUE(ended) << name << ": the episode never ended";
    EXPECT_EQ((*ended)["reason"], "error") << ended->dump();
    EXPECT_NE((*ended)["error"].get<std::string>().find(wanted), std::string::npos)
        << ended->dump();
    ASSERT_TRUE(wait(ws, "recorded", seconds(30))) << name << ": not recorded";
    EXPECT_TRUE(station.alive());
  }
}

TEST_F(RemotePolicyTest,
       StopIsAnsweredAtOnceWhileAServerHangsOrCannotBeReachedAndViewersKeepTheirFrames) {
  BadServer hangs("hang"), reset_hangs("reset-hang");
  FullAcceptQueue full;
  const auto spec = [](const char* protocol, std::uint16_t port, const char* name,
                       const char* timeout) {
    return std::string(protocol) + ":http://127.0.0.1:" + std::to_string(port) + ",name=" + name +
           ",timeout=" + timeout + ",retries=2";
  };
  const fs::path recordings = *dir_ / "stop-recordings";
  StationProcess station(
      STATION_BINARY,
      {"--scene", "drawer", "--recordings", recordings.string(), "--stream-size", "160x120",
       "--fps", "10", "--remote-policy", spec("openvla", hangs.port(), "hangs", "30"),
       "--remote-policy", spec("octo", reset_hangs.port(), "reset-hangs", "30"), "--remote-policy",
       spec("openvla", full.port(), "full", "30"), "--remote-policy",
       spec("openvla", full.port(), "full-short", "1")});
  WsClient ws("127.0.0.1", station.port());
  frames_in(ws, 1.0);  // the stream settles
  for (const char* name : {"hangs", "reset-hangs", "full", "hangs"}) {
    ws.send_json(
        {{"type", "start"}, {"driver", "policy"}, {"policy", name}, {"conditioning", "language"}});
    ASSERT_TRUE(wait(ws, "episode_started", seconds(5)))
        << name << ": the start waited on the server";
    // a world waiting for its policy is republished every 500 ms; a frozen thread sends none
    const int frames = frames_in(ws, 2.0);
    EXPECT_GE(frames, 3) << name << ": the live view froze while the server hung";
    const auto asked = std::chrono::steady_clock::now();
    ws.send_json({{"type", "stop"}});
    const auto ended = wait(ws, "episode_ended", seconds(5));
    const double answered_s =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - asked).count();
    ASSERT_TRUE(ended) << name << ": stop was not answered";
    EXPECT_LT(answered_s, 1.0) << name;
    EXPECT_EQ((*ended)["reason"], "stopped") << ended->dump();
  }
  // with a short time-out, the unreachable server ends the episode by itself, saying why
  ws.send_json({{"type", "start"},
                {"driver", "policy"},
                {"policy", "full-short"},
                {"conditioning", "language"}});
  ASSERT_TRUE(wait(ws, "episode_started", seconds(5)));
  const auto ended = wait(ws, "episode_ended", seconds(20));
  ASSERT_TRUE(ended) << "the unreachable server's episode never ended";
  EXPECT_EQ((*ended)["reason"], "error");
  EXPECT_NE((*ended)["error"].get<std::string>().find("(connecting): no response within 1000 ms"),
            std::string::npos)
      << ended->dump();
  EXPECT_TRUE(station.alive());
}

TEST_F(RemotePolicyTest, PolicyServeRefusesOverflowingArraysCrossSiteRequestsAndWrongTokens) {
  const fs::path token = *dir_ / "serve-token";
  std::ofstream(token) << "t0ken\n";
  fs::permissions(token, fs::perms::owner_read | fs::perms::owner_write);
  StationProcess server(STATION_BINARY, {"--token-file", token.string()},
                        {"policy-serve", checkpoint()});
  const auto post = [&](const std::string& target, const std::string& body,
                        std::map<std::string, std::string> headers) {
    return http_request("127.0.0.1", server.port(), target, "POST", body, headers);
  };
  const std::map<std::string, std::string> authorised = {{"Authorization", "Bearer t0ken"},
                                                         {"Content-Type", "application/json"}};
  ASSERT_EQ(post("/reset", R"({"instruction": "open the drawer"})", authorised).status, 200);
  for (const std::string shape : {"[2305843009213693952]", "[4294967296, 4294967296, 4]", "[-1]",
                                  "[18446744073709551615]", "[1,1,1,1,1,1,1,1,1]"}) {
    const std::string array = R"({"__numpy__": "", "dtype": "<f4", "shape": )" + shape + "}";
    const HttpResult r =
        post("/query", R"({"proprio": )" + array + R"(, "object_state": [0]})", authorised);
    EXPECT_EQ(r.status, 400) << shape << ": " << r.body;
    const HttpResult image = post(
        "/query",
        R"({"proprio": [0,0,0,0,0,0,1], "object_state": [0], "image": {"__numpy__": "", "dtype": "|u1", "shape": )" +
            shape + "}}",
        authorised);
    EXPECT_LT(image.status, 500) << shape << ": " << image.body;
    ASSERT_TRUE(server.alive()) << shape;
  }
  EXPECT_THROW(
      numbers_of(json{{"__numpy__", ""}, {"dtype", "<f4"}, {"shape", {2305843009213693952LL}}}),
      std::invalid_argument);
  EXPECT_THROW(image_of_numpy(
                   json{{"__numpy__", ""}, {"dtype", "|u1"}, {"shape", {1LL << 31, 1LL << 31, 3}}}),
               std::invalid_argument);

  // the station's guards: a cross-site text/plain reset, a foreign Host, no or a wrong token
  const HttpResult cross_site = post("/reset", R"({"instruction": "x"})",
                                     {{"Authorization", "Bearer t0ken"},
                                      {"Content-Type", "text/plain"},
                                      {"Origin", "http://evil.example"}});
  EXPECT_EQ(cross_site.status, 403) << cross_site.body;
  const HttpResult rebound = post("/reset", R"({"instruction": "x"})",
                                  {{"Authorization", "Bearer t0ken"},
                                   {"Content-Type", "application/json"},
                                   {"Host", "evil.example"}});
  EXPECT_EQ(rebound.status, 403) << rebound.body;
  const HttpResult anonymous = http_request("127.0.0.1", server.port(), "/info");
  EXPECT_EQ(anonymous.status, 401) << anonymous.body;
  EXPECT_EQ(anonymous.headers.at("x-frame-options"), "DENY");
  EXPECT_EQ(http_request("127.0.0.1", server.port(), "/info", "GET", "",
                         {{"Authorization", "Bearer t0ken"}})
                .status,
            200);
  const HttpResult bad_bytes = http_request("127.0.0.1", server.port(), "/%FF\xC3", "GET", "",
                                            {{"Authorization", "Bearer t0ken"}});
  EXPECT_EQ(bad_bytes.status, 404) << bad_bytes.body;
  EXPECT_FALSE(json::parse(bad_bytes.body, nullptr, false).is_discarded()) << bad_bytes.body;
  // off loopback it needs a token or an explicit --no-token
  const auto [status, output] = run_command(std::string(STATION_BINARY) + " policy-serve " +
                                            checkpoint() + " --host 0.0.0.0 --port 0");
  EXPECT_EQ(status, 2) << output;
  EXPECT_NE(output.find("is off loopback: give a token"), std::string::npos) << output;

  // and the station drives with it through the token file
  const fs::path recordings = *dir_ / "token-recordings";
  StationProcess station(STATION_BINARY,
                         {"--scene", "drawer", "--recordings", recordings.string(), "--stream-size",
                          "160x120", "--remote-policy",
                          "openvla:http://127.0.0.1:" + std::to_string(server.port()) +
                              ",name=guarded,token-file=" + token.string()});
  WsClient ws("127.0.0.1", station.port());
  ws.send_json({{"type", "reset"}, {"task", "open_drawer"}, {"seed", 7}});
  ws.send_json({{"type", "start"},
                {"driver", "policy"},
                {"policy", "guarded"},
                {"conditioning", "language"}});
  ASSERT_TRUE(wait(ws, "episode_started", seconds(20)));
  const auto status_event = ws.wait_event_until(
      "status",
      [](const json& e) { return !e["episode"].is_null() && e["episode"]["step"].get<int>() >= 3; },
      seconds(30));
  EXPECT_TRUE(status_event) << "the guarded server's actions did not drive the arm";
}

TEST_F(RemotePolicyTest, PolicyServeOutOfDescriptorsWaitsRatherThanSpinsAndLimitsConnections) {
  StationProcess server(
      "/bin/sh", {"--max-connections", "100000", "--max-connections-per-address", "100000"},
      {"-c", "ulimit -n 64 && exec \"$0\" \"$@\"", STATION_BINARY, "policy-serve", checkpoint()});
  std::vector<int> held;
  sockaddr_in address{};
  address.sin_family = AF_INET;
  address.sin_port = htons(server.port());
  address.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  for (int i = 0; i < 150; ++i) {
    const int c = ::socket(AF_INET, SOCK_STREAM, 0);
    if (c < 0 || ::connect(c, reinterpret_cast<sockaddr*>(&address), sizeof address) != 0) break;
    held.push_back(c);
  }
  std::this_thread::sleep_for(seconds(1));
  const double before = cpu_seconds(server.pid());
  std::this_thread::sleep_for(seconds(3));
  const double used = cpu_seconds(server.pid()) - before;
  std::printf("policy-serve CPU with %zu connections past its descriptor limit: %.2f s in 3 s\n",
              held.size(), used);
  EXPECT_LT(used, 1.0) << "the accept loop spins at the descriptor limit";
  for (const int c : held) ::close(c);

  // and past its connection limit per address a client gets 503 at once
  StationProcess limited(STATION_BINARY, {"--max-connections-per-address", "2"},
                         {"policy-serve", checkpoint()});
  std::vector<int> two;
  address.sin_port = htons(limited.port());
  for (int i = 0; i < 2; ++i) {
    two.push_back(::socket(AF_INET, SOCK_STREAM, 0));
    ASSERT_EQ(::connect(two.back(), reinterpret_cast<sockaddr*>(&address), sizeof address), 0);
  }
  std::this_thread::sleep_for(milliseconds(300));
  const HttpResult busy = http_request("127.0.0.1", limited.port(), "/info");
  EXPECT_EQ(busy.status, 503) << busy.body;
  EXPECT_NE(busy.body.find("2 open connections from 127.0.0.1"), std::string::npos) << busy.body;
  for (const int c : two) ::close(c);
}

TEST_F(RemotePolicyTest, EvalOfAPolicyServeServerGivesItsCheckpointsOutcomesAndAFailingServerFailsItsEpisodes) {
  StationProcess server(STATION_BINARY, {}, {"policy-serve", checkpoint()});
  const std::string url = "http://127.0.0.1:" + std::to_string(server.port());
  const std::string station = STATION_BINARY;
  const std::string common = " --suite drawer:open_drawer,drawer:close_drawer --conditioning both --seeds 1000-1001 "
                             "--workers 2 --video none --out ";
  const fs::path local = *dir_ / "eval-local", remote = *dir_ / "eval-remote", dead = *dir_ / "eval-dead";
  for (const fs::path& d : {local, remote, dead}) fs::remove_all(d);
  auto [status, output] = run_command(station + " eval --policy " + checkpoint() + common + local.string());
  ASSERT_EQ(status, 0) << output;
  std::tie(status, output) =
      run_command(station + " eval --remote-policy octo:" + url + ",name=octo-tiny" + common + remote.string());
  ASSERT_EQ(status, 0) << output;
  EXPECT_NE(output.find("remote:octo-tiny"), std::string::npos) << output;
  const auto remote_rows = eval::read_rows(eval::RunFolder(remote));
  ASSERT_EQ(remote_rows.size(), 8u) << "2 tasks x 2 seeds x 2 conditionings";
  expect_same_outcomes(remote_rows, eval::read_rows(eval::RunFolder(local)));
  for (const auto& [index, row] : remote_rows) EXPECT_EQ(row.error, "") << index;

  // nothing listens on port 1: every episode ends at once with the error, and the run finishes
  std::tie(status, output) = run_command(station + " eval --remote-policy openvla:http://127.0.0.1:1,name=dead," +
                                         "retries=0,timeout=1 --suite drawer:open_drawer --conditioning language "
                                         "--seeds 1000-1001 --workers 1 --video none --out " + dead.string());
  ASSERT_EQ(status, 0) << output;
  const auto dead_rows = eval::read_rows(eval::RunFolder(dead));
  ASSERT_EQ(dead_rows.size(), 2u);
  for (const auto& [index, row] : dead_rows) {
    EXPECT_FALSE(row.success);
    EXPECT_EQ(row.steps, 0);
    EXPECT_NE(row.error.find("the policy failed: "), std::string::npos) << row.error;
    EXPECT_NE(row.error.find("127.0.0.1:1"), std::string::npos) << "names the server: " << row.error;
    EXPECT_TRUE(fs::exists(dead / "episodes" / (row.episode_id + ".h5"))) << "recorded like any other";
  }

  // an octo server that keeps one conditioning for all its clients cannot be shared by workers
  BadServer sessionless("garbage");
  const std::string sessionless_spec = "octo:http://127.0.0.1:" + std::to_string(sessionless.port()) + ",name=stateful";
  std::tie(status, output) = run_command(station + " eval --remote-policy " + sessionless_spec +
                                         " --suite drawer:open_drawer --conditioning language --seeds 1000-1001 "
                                         "--workers 2 --out " + (*dir_ / "eval-sessionless").string());
  EXPECT_EQ(status, 2) << output;
  EXPECT_NE(output.find("'stateful': its server does not keep a conditioning per session"), std::string::npos) << output;
  EXPECT_FALSE(fs::exists(*dir_ / "eval-sessionless" / "run.json")) << "refused before anything is written";

  // an OpenVLA server takes no goals
  std::tie(status, output) = run_command(station + " eval --remote-policy openvla:" + url +
                                         " --suite drawer:open_drawer --conditioning goal --out " +
                                         (*dir_ / "eval-vla-goal").string());
  EXPECT_EQ(status, 2) << output;
  EXPECT_NE(output.find("(openvla) does not take goal conditioning"), std::string::npos) << output;
}

TEST(RemotePolicySpecTest, BadSpecsAreRefusedNamingWhatIsWrong) {
  const RemotePolicyOptions o = parse_remote_policy("octo:http://gpu-box:9000/v1/,name=octo-s,timeout=2.5,retries=0,image=224");
  EXPECT_EQ(o.protocol, "octo");
  EXPECT_EQ(o.host, "gpu-box");
  EXPECT_EQ(o.port, 9000);
  EXPECT_EQ(o.base, "/v1");
  EXPECT_EQ(o.name, "octo-s");
  EXPECT_EQ(o.timeout, milliseconds(2500));
  EXPECT_EQ(o.retries, 0);
  EXPECT_EQ(o.image_size, 224);
  EXPECT_EQ(parse_remote_policy("openvla:http://10.0.0.2").name, "10.0.0.2-80");
  for (const auto& [spec, wanted] : std::vector<std::pair<std::string, std::string>>{
           {"rt2:http://x:1", "unknown protocol 'rt2'"},
           {"octo:https://x:1", "https is not supported"},
           {"octo:ftp://x", "must begin with http://"},
           {"octo:http://:80", "no host"},
           {"octo:http://x:http", "port 'http' is not a number"},
           {"octo:http://x:70000", "outside 1..65535"},
           {"octo:http://x,name=a/b", "name 'a/b'"},
           {"octo:http://x,timeout=forever", "timeout"},
           {"octo:http://x,colour=red", "unknown option 'colour'"},
           {"octo:http://x,retries", "has no value"}}) {
    try {
      parse_remote_policy(spec);
      ADD_FAILURE() << spec << " was accepted";
    } catch (const std::invalid_argument& e) {
      EXPECT_NE(std::string(e.what()).find(wanted), std::string::npos) << spec << ": " << e.what();
    }
  }
}

TEST(NumpyTest, ImagesAndActionsRoundTripAsJsonNumpyWritesThem) {
  sim::Image image{2, 1, {1, 2, 3, 250, 251, 252}};
  const json encoded = numpy_image(image);
  EXPECT_EQ(encoded["dtype"], "|u1");
  EXPECT_EQ(encoded["shape"], json({1, 2, 3}));
  EXPECT_EQ(encoded["__numpy__"], "AQID+vv8");  // base64.b64encode(bytes([1,2,3,250,251,252]))
  EXPECT_EQ(image_of_numpy(encoded).rgb, image.rgb);
  // np.array([0.5, -1.0], dtype=np.float32) as json_numpy writes it
  EXPECT_EQ(numbers_of(json{{"__numpy__", "AAAAPwAAgL8="}, {"dtype", "<f4"}, {"shape", {2}}}),
            std::vector<double>({0.5, -1.0}));
  EXPECT_EQ(numbers_of(json::parse("[1, 2.5]")), std::vector<double>({1, 2.5}));
  EXPECT_THROW(numbers_of(json{{"__numpy__", "AAAAPw=="}, {"dtype", "<f4"}, {"shape", {2}}}), std::invalid_argument);
  EXPECT_THROW(numbers_of(json::parse(R"(["a"])")), std::invalid_argument);
  EXPECT_THROW(image_of_numpy(json{{"__numpy__", "AQID"}, {"dtype", "|u1"}, {"shape", {1, 2, 3}}}), std::invalid_argument);
}

}  // namespace
}  // namespace tra::station
