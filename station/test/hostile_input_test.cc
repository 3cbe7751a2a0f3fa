// What an attacker sent a real `station serve` on loopback (issue 31), answered as it should be:
// invalid UTF-8 and characters cut in half in targets, queries, ids, headers and WebSocket
// text; an endless chunk line and oversized headers; a manifest path as a scene; token guesses;
// one address holding every connection; a burst of huge teleop commands; an idle demo; a locked
// index. Each gets a 4xx or an error event, the station serves on, and the demo being recorded
// meanwhile is recorded.

#include <sqlite3.h>
#include <sys/stat.h>
#include <unistd.h>

#include <gtest/gtest.h>

#include <chrono>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <memory>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include <nlohmann/json.hpp>

#include "base/station_process.h"
#include "net/ws_client.h"
#include "raw_client.h"

namespace tra::station {
namespace {

namespace fs = std::filesystem;
using nlohmann::json;
using std::chrono::milliseconds;
using std::chrono::seconds;
using Clock = std::chrono::steady_clock;

// one raw request and the whole answer (the station closes after an error, or the client does
// after `limit_s`)
std::string exchange(std::uint16_t port, const std::string& request, double limit_s = 5.0) {
  RawClient client(port);
  client.try_send(request);
  return client.read_until_closed(limit_s).value_or("(still open)");
}

int status_of(const std::string& answer) {
  if (answer.rfind("HTTP/1.1 ", 0) != 0 || answer.size() < 12) return 0;
  return std::stoi(answer.substr(9, 3));
}

std::string body_of(const std::string& answer) {
  const auto end = answer.find("\r\n\r\n");
  return end == std::string::npos ? "" : answer.substr(end + 4);
}

std::string get(std::uint16_t port, const std::string& target, const std::string& host = "") {
  return "GET " + target +
         " HTTP/1.1\r\nHost: " + (host.empty() ? "127.0.0.1:" + std::to_string(port) : host) +
         "\r\nConnection: close\r\n\r\n";
}

// the first event of `type`, skipping frames and other events
std::optional<json> wait_for(WsClient& ws, const std::string& type, seconds timeout) {
  return ws.wait_event(type, timeout);
}

fs::path token_file(const fs::path& dir, const std::string& token) {
  const fs::path file = dir / "token";
  std::ofstream(file) << token << "\n";
  fs::permissions(file, fs::perms::owner_read | fs::perms::owner_write);
  return file;
}

TEST(HostileInputTest, BadBytesAnywhereGet4xxAndTheDemoInProgressIsStillRecorded) {
  const fs::path dir = fresh_dir("hostile-bytes");
  StationProcess station(
      STATION_BINARY, {"--scene", "drawer", "--recordings", (dir / "rec").string(), "--stream-size",
                       "160x120", "--token-file", token_file(dir, "s3cret").string()});
  const std::uint16_t port = station.port();

  // an operator records a teleop demo all the while
  WsClient operator_ws("127.0.0.1", port);
  operator_ws.send_json({{"type", "hello"}, {"token", "s3cret"}, {"name", "op"}});
  operator_ws.send_json({{"type", "start"}, {"driver", "teleop"}});
  ASSERT_TRUE(wait_for(operator_ws, "episode_started", seconds(10)));
  operator_ws.send_json({{"type", "teleop"}, {"action", {0.01, 0, 0, 0, 0, 0, 1}}});

  const std::string a79(79, 'a');
  struct Case {
    std::string request;
    int status;
  };
  const std::vector<Case> cases = {
      {get(port, "/api/episodes?success=%C3"), 400},
      {get(port, "/api/tasks?scene=%FF"), 400},
      {get(port, "/api/episodes/" + a79 + "%C3%A9"), 400},
      {get(port, "/api/policies/%FF/metrics"), 404},
      {get(port, "/api/episodes?physics=%FF%FE"), 400},
      {get(port, "/api/episodes?limit=%C3"), 400},
      {get(port, "/api/suites/" + a79 + "%E2%82"), 400},
      {get(port, "/api/goals/%FF/x.jpg"), 400},
      {get(port, "/api/%C3%28"), 404},
      {get(port, "/%FF%FE.html"), 404},
      {get(port, "/api/health", "\xFF\xFE"), 403},
      {get(port, "/api/health", "\xC3:80"), 403},
      {"POST /api/episodes/x/scores HTTP/1.1\r\nHost: 127.0.0.1\r\nContent-Type: \xFFjson\r\n"
       "Content-Length: 2\r\n\r\n{}",
       403},
      {"POST /api/episodes/x/scores HTTP/1.1\r\nHost: 127.0.0.1\r\nContent-Type: "
       "application/json\r\n"
       "Origin: http://\xC3\r\nContent-Length: 2\r\n\r\n{}",
       403},
      {"GET /\xFF\xFE HTTP/1.1\r\nHost: 127.0.0.1\r\nConnection: close\r\n\r\n", 404},
  };
  for (const Case& c : cases) {
    const std::string answer = exchange(port, c.request);
    EXPECT_EQ(status_of(answer), c.status) << c.request << "\n-> " << answer;
    const json body = json::parse(body_of(answer), nullptr, false);
    EXPECT_TRUE(body.is_object() && body.contains("error")) << c.request << "\n-> " << answer;
    ASSERT_TRUE(station.alive()) << "the station died of:\n" << c.request;
  }

  // WebSocket text from a viewer without the token: a type cut inside a character at 80 bytes,
  // and a name that is cut at 64
  WsClient stranger("127.0.0.1", port);
  stranger.send_json({{"type", std::string(78, 'x') + "\xC3\xA9\xC3\xA9"}});
  const auto unknown = wait_for(stranger, "error", seconds(5));
  ASSERT_TRUE(unknown) << "no error event for an unknown command";
  EXPECT_NE(unknown->value("message", "").find("unknown command"), std::string::npos)
      << unknown->dump();
  stranger.send_json(
      {{"type", "hello"}, {"name", std::string(63, 'n') + "\xC3\xA9"}, {"token", "guess"}});
  EXPECT_TRUE(wait_for(stranger, "error", seconds(5))) << "a wrong token is answered";
  stranger.send_text("{\"type\": \"\xFF\"}");  // not UTF-8: Beast closes this viewer's connection
  std::this_thread::sleep_for(milliseconds(300));
  ASSERT_TRUE(station.alive());

  EXPECT_EQ(http_request("127.0.0.1", port, "/api/health").status, 200);
  operator_ws.send_json({{"type", "save_demo"}});
  const auto ended = wait_for(operator_ws, "episode_ended", seconds(10));
  ASSERT_TRUE(ended) << "the demo did not end";
  EXPECT_EQ((*ended)["saved"], true);
  const auto recorded = wait_for(operator_ws, "recorded", seconds(30));
  ASSERT_TRUE(recorded) << "the demo recorded through the attack was lost";
  EXPECT_TRUE(fs::exists(dir / "rec" / ((*recorded)["id"].get<std::string>() + ".h5")));
  fs::remove_all(dir);
}

TEST(HostileInputTest, EndlessChunkLinesAndOversizedHeadersAreRefusedWithoutGrowingTheStation) {
  const fs::path dir = fresh_dir("hostile-lines");
  StationProcess station(STATION_BINARY, {"--scene", "drawer", "--recordings", dir.string(),
                                          "--stream-size", "160x120", "--body-timeout", "60"});
  const std::uint16_t port = station.port();
  std::this_thread::sleep_for(seconds(2));  // the station settles
  const long long before = resident_bytes(station.pid());

  // a chunk-size line whose extension never ends: 32 MB of it
  RawClient endless(port);
  endless.try_send(
      "POST /api/episodes/x/scores HTTP/1.1\r\nHost: 127.0.0.1\r\nContent-Type: "
      "application/json\r\nTransfer-Encoding: chunked\r\n\r\n5;ext=");
  const std::string megabyte(1 << 20, 'a');
  int sent_mb = 0;
  while (sent_mb < 32 && endless.try_send(megabyte)) ++sent_mb;
  const auto refused = endless.read_until_closed(10.0);
  ASSERT_TRUE(refused) << "the station kept reading the endless line";
  EXPECT_EQ(status_of(*refused), 431) << *refused;
  EXPECT_LT(sent_mb, 32) << "the station took 32 MB of one chunk line";
  const long long after = resident_bytes(station.pid());
  std::printf("station memory: %lld MB before, %lld MB after %d MB of chunk line\n", before >> 20,
              after >> 20, sent_mb);
  EXPECT_LT(after - before, 16LL << 20) << "the endless line was buffered";

  const std::string big_header =
      "GET /api/health HTTP/1.1\r\nHost: 127.0.0.1\r\nX-Pad: " + std::string(20000, 'p') +
      "\r\n\r\n";
  EXPECT_EQ(status_of(exchange(port, big_header)), 431);
  const std::string bad_length =
      "POST /api/episodes/x/scores HTTP/1.1\r\nHost: 127.0.0.1\r\nContent-Type: "
      "application/json\r\n"
      "Content-Length: 12abc\r\n\r\n{}";
  const std::string answer = exchange(port, bad_length);
  EXPECT_EQ(status_of(answer), 400) << answer;
  EXPECT_NE(body_of(answer).find("malformed request"), std::string::npos) << answer;
  EXPECT_EQ(http_request("127.0.0.1", port, "/api/health").status, 200);
  fs::remove_all(dir);
}

TEST(HostileInputTest, AResetSceneMustBeOneOfTheStationsScenes) {
  const fs::path dir = fresh_dir("hostile-scene");
  fs::create_directories(dir / "evil");
  std::ofstream(dir / "evil" / "x.json") << R"({"name": "x", "mjcf": "x.xml"})";
  StationProcess station(STATION_BINARY, {"--scene", "drawer", "--recordings",
                                          (dir / "rec").string(), "--stream-size", "160x120"});
  WsClient ws("127.0.0.1", station.port());
  for (const std::string& scene :
       {(dir / "evil" / "x.json").string(), (dir / "evil" / "none.json").string(),
        std::string("../scenes/drawer"), std::string("drawer/../drawer")}) {
    ws.send_json({{"type", "reset"}, {"scene", scene}});
    const auto error = wait_for(ws, "error", seconds(10));
    ASSERT_TRUE(error) << scene << " was taken";
    const std::string message = (*error)["message"];
    EXPECT_NE(message.find("no scene '" + scene + "' (scenes: "), std::string::npos) << message;
    EXPECT_NE(message.find("drawer"), std::string::npos) << message;
  }
  ws.send_json({{"type", "reset"}, {"scene", "drawer"}, {"seed", 3}});
  const auto status = ws.wait_event_until(
      "status", [](const json& s) { return s["seed"] == 3; }, seconds(10));
  EXPECT_TRUE(status) << "a listed scene is still taken";
  fs::remove_all(dir);
}

TEST(HostileInputTest, ResponsesForbidFramingAndTokenGuessesAreBackedOff) {
  const fs::path dir = fresh_dir("hostile-token");
  setenv("TRA_STATION_TOKEN", "from-the-environment", 1);
  StationProcess station(STATION_BINARY, {"--scene", "drawer", "--recordings",
                                          (dir / "rec").string(), "--stream-size", "160x120"});
  unsetenv("TRA_STATION_TOKEN");
  const std::uint16_t port = station.port();
  const HttpResult page = http_request("127.0.0.1", port, "/api/health");
  EXPECT_EQ(json::parse(page.body)["token_required"], true) << "TRA_STATION_TOKEN was not taken";
  EXPECT_EQ(page.headers.at("x-frame-options"), "DENY");
  EXPECT_EQ(page.headers.at("content-security-policy"), "frame-ancestors 'none'");
  EXPECT_EQ(http_request("127.0.0.1", port, "/").headers.count("x-frame-options"), 1u);

  const auto score = [&](const std::string& token) {
    return http_request("127.0.0.1", port, "/api/episodes/none/scores", "POST",
                        R"({"label": "fail"})", {{"Authorization", "Bearer " + token}});
  };
  EXPECT_EQ(score("from-the-environment").status, 404)
      << "the right token passes (no such episode)";
  for (int i = 0; i < 5; ++i) EXPECT_EQ(score("guess" + std::to_string(i)).status, 403);
  const HttpResult backed_off = score("from-the-environment");
  EXPECT_EQ(backed_off.status, 429)
      << "even the right token waits out the back-off: " << backed_off.body;
  EXPECT_NE(backed_off.body.find("too many wrong tokens from 127.0.0.1"), std::string::npos)
      << backed_off.body;
  WsClient ws("127.0.0.1", port);
  ws.send_json({{"type", "hello"}, {"token", "guess"}});
  const auto refused = wait_for(ws, "error", seconds(5));
  ASSERT_TRUE(refused);
  EXPECT_NE((*refused)["message"].get<std::string>().find("too many wrong tokens"),
            std::string::npos);
  std::this_thread::sleep_for(milliseconds(1200));  // the first back-off is a second
  EXPECT_EQ(score("from-the-environment").status, 404) << "the back-off ends";

  // --token and --token-file together, and a token file that is empty, are refused by name
  std::ofstream(dir / "empty") << "\n";
  for (const auto& [flags, expected] : std::vector<std::pair<std::string, std::string>>{
           {"--token a --token-file " + (dir / "empty").string(),
            "--token and --token-file: give one of them"},
           {"--token-file " + (dir / "empty").string(), "the token is empty"},
           {"--token-file " + (dir / "missing").string(), "cannot read a line from it"}}) {
    const auto [status, output] = run_command(std::string(STATION_BINARY) + " serve --port 0 " +
                                              flags + " --recordings " + (dir / "rec").string());
    EXPECT_EQ(status, 2) << flags << ": " << output;
    EXPECT_NE(output.find(expected), std::string::npos) << output;
  }
  fs::remove_all(dir);
}

TEST(HostileInputTest, OneAddressCannotHoldEveryConnection) {
  const fs::path dir = fresh_dir("hostile-slots");
  StationProcess station(
      STATION_BINARY, {"--scene", "drawer", "--recordings", dir.string(), "--stream-size",
                       "160x120", "--max-connections", "8", "--max-connections-per-address", "3"});
  const std::uint16_t port = station.port();
  std::vector<RawClient> held;
  for (int i = 0; i < 3; ++i) held.emplace_back(port, "127.0.0.2");
  std::this_thread::sleep_for(milliseconds(300));  // accepted and counted
  const std::string refused = exchange(port, get(port, "/api/health"), 5.0);
  RawClient fourth(port, "127.0.0.2");
  fourth.try_send(get(port, "/api/health"));
  const auto busy = fourth.read_until_closed(5.0);
  ASSERT_TRUE(busy);
  EXPECT_EQ(status_of(*busy), 503) << *busy;
  EXPECT_NE(busy->find("3 open connections from 127.0.0.2"), std::string::npos) << *busy;
  EXPECT_EQ(status_of(refused), 200) << "another address is still served: " << refused;
  fs::remove_all(dir);
}

TEST(HostileInputTest, OutOfFileDescriptorsTheStationWaitsRatherThanSpins) {
  const fs::path dir = fresh_dir("hostile-descriptors");
  // the station under a low descriptor limit (the shell sets it, then becomes the station)
  StationProcess station(
      "/bin/sh",
      {"--scene", "drawer", "--recordings", dir.string(), "--stream-size", "160x120",
       "--max-connections", "100000", "--max-connections-per-address", "100000"},
      {"-c", "ulimit -n 256 && exec \"$0\" \"$@\"", STATION_BINARY, "serve"});
  const std::uint16_t port = station.port();
  std::vector<std::unique_ptr<RawClient>> held;
  for (int i = 0; i < 400; ++i) {
    try {
      held.push_back(std::make_unique<RawClient>(port));
    } catch (const std::runtime_error&) {
      break;  // this process's own limit
    }
  }
  std::this_thread::sleep_for(seconds(1));
  const double before = cpu_seconds(station.pid());
  std::this_thread::sleep_for(seconds(3));
  const double used = cpu_seconds(station.pid()) - before;
  std::printf("station CPU with %zu connections past its descriptor limit: %.2f s in 3 s\n",
              held.size(), used);
  EXPECT_LT(used, 1.0) << "the accept loop spins at the descriptor limit";
  held.clear();
  const auto served_by = Clock::now() + seconds(20);
  int status = 0;
  while (status != 200 && Clock::now() < served_by) {
    try {
      status = http_request("127.0.0.1", port, "/api/health", "GET", "", {}, seconds(2)).status;
    } catch (const std::runtime_error&) {
      std::this_thread::sleep_for(milliseconds(200));
    }
  }
  EXPECT_EQ(status, 200) << "the station did not serve again once descriptors were free";
  fs::remove_all(dir);
}

TEST(HostileInputTest, ABurstOfHugeTeleopCommandsDoesNotPileUp) {
  const fs::path dir = fresh_dir("hostile-burst");
  StationProcess station(STATION_BINARY, {"--scene", "drawer", "--recordings", dir.string(),
                                          "--stream-size", "160x120"});
  WsClient ws("127.0.0.1", station.port());
  ASSERT_TRUE(wait_for(ws, "welcome", seconds(5)));
  std::this_thread::sleep_for(seconds(1));
  const long long before = resident_bytes(station.pid());
  const std::string pad(58 * 1000, 'p');
  for (int i = 0; i < 600; ++i) {
    ws.send_json(
        {{"type", "teleop"}, {"seq", i + 1}, {"action", {0.001, 0, 0, 0, 0, 0, 1}}, {"pad", pad}});
  }
  std::this_thread::sleep_for(seconds(2));
  const long long after = resident_bytes(station.pid());
  std::printf("station memory: %lld MB before, %lld MB after 600 teleop commands of 58 KB\n",
              before >> 20, after >> 20);
  EXPECT_LT(after - before, 64LL << 20) << "the commands piled up";
  const auto status = ws.wait_event_until(
      "status", [](const json&) { return true; }, seconds(5));
  EXPECT_TRUE(status) << "the station stopped reporting";
  fs::remove_all(dir);
}

TEST(HostileInputTest, TheWatchdogEndsAnIdleDemoAsStalledAndRecordsIt) {
  const fs::path dir = fresh_dir("hostile-watchdog");
  StationProcess station(STATION_BINARY,
                         {"--scene", "drawer", "--recordings", dir.string(), "--stream-size",
                          "160x120", "--stall-after", "teleop=1.5"});
  WsClient ws("127.0.0.1", station.port());
  ws.send_json({{"type", "start"}, {"driver", "teleop"}});
  ASSERT_TRUE(wait_for(ws, "episode_started", seconds(10)));
  const auto ended = wait_for(ws, "episode_ended", seconds(10));
  ASSERT_TRUE(ended) << "an idle demo ran on";
  EXPECT_EQ((*ended)["reason"], "stalled") << ended->dump();
  const std::string error = (*ended)["error"];
  const auto idle = error.find("no control step for ");
  ASSERT_NE(idle, std::string::npos) << error;
  EXPECT_GE(std::stod(error.substr(idle + 20)), 1.5) << error;
  EXPECT_NE(error.find("(the teleop limit is 1.5 s)"), std::string::npos) << error;
  const auto recorded = wait_for(ws, "recorded", seconds(30));
  ASSERT_TRUE(recorded) << "the stalled demo was not recorded";
  const auto [status, output] =
      run_command(std::string(STATION_BINARY) + " serve --stall-after teleop=soon");
  EXPECT_EQ(status, 2) << output;
  EXPECT_NE(output.find("--stall-after teleop"), std::string::npos) << output;
  fs::remove_all(dir);
}

// holds an exclusive lock on a store's index (as another process writing it would) until reset
class IndexLock {
 public:
  explicit IndexLock(const fs::path& database) {
    EXPECT_EQ(sqlite3_open(database.c_str(), &db_), SQLITE_OK);
    EXPECT_EQ(sqlite3_exec(db_, "BEGIN EXCLUSIVE", nullptr, nullptr, nullptr), SQLITE_OK);
  }
  ~IndexLock() {
    sqlite3_exec(db_, "ROLLBACK", nullptr, nullptr, nullptr);
    sqlite3_close(db_);
  }

 private:
  sqlite3* db_ = nullptr;
};

TEST(HostileInputTest, ALockedIndexCostsOneEpisodesRowAndRecordingResumesOnceItIsGone) {
  const fs::path dir = fresh_dir("hostile-lock");
  StationProcess station(STATION_BINARY, {"--scene", "drawer", "--recordings", dir.string(),
                                          "--stream-size", "160x120"});
  const std::uint16_t port = station.port();
  WsClient ws("127.0.0.1", port);
  const auto demo = [&] {
    ws.send_json({{"type", "start"}, {"driver", "teleop"}});
    EXPECT_TRUE(wait_for(ws, "episode_started", seconds(10)));
    ws.send_json({{"type", "teleop"}, {"action", {0.01, 0, 0, 0, 0, 0, 1}}});
    std::this_thread::sleep_for(milliseconds(600));
    ws.send_json({{"type", "save_demo"}});
  };
  {
    auto lock = std::make_unique<IndexLock>(dir / "index.sqlite");
    demo();
    // while the recorder waits on the lock, and a score waits on it too, the network answers
    std::thread score([&] {
      http_request("127.0.0.1", port, "/api/episodes/none/scores", "POST", R"({"label": "fail"})");
    });
    std::this_thread::sleep_for(milliseconds(300));
    const auto asked = Clock::now();
    EXPECT_EQ(http_request("127.0.0.1", port, "/api/health").status, 200);
    EXPECT_LT(std::chrono::duration<double>(Clock::now() - asked).count(), 1.0)
        << "the network thread waited on the locked index";
    const auto failed = ws.wait_event_until(
        "error",
        [](const json& e) {
          return e["message"].get<std::string>().find("not indexed") != std::string::npos;
        },
        seconds(20));
    ASSERT_TRUE(failed) << "no error said the episode was not indexed";
    score.join();
    std::this_thread::sleep_for(seconds(2));
    lock.reset();
  }
  std::this_thread::sleep_for(milliseconds(1200));  // the store's health is cached for a second
  demo();
  const auto recorded = wait_for(ws, "recorded", seconds(30));
  ASSERT_TRUE(recorded) << "recording did not resume once the lock was gone";
  const json listed = json::parse(http_request("127.0.0.1", port, "/api/episodes").body);
  bool found = false;
  for (const json& e : listed["episodes"]) found = found || e["id"] == (*recorded)["id"];
  EXPECT_TRUE(found) << "the episode after the lock was not indexed: " << listed.dump();
  fs::remove_all(dir);
}

}  // namespace
}  // namespace tra::station
