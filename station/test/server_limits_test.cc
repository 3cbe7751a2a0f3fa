// The station's time-outs and its connection limit, against a real `station serve` on loopback
// with raw TCP clients that misbehave as slowloris clients and dead peers do.

#include <gtest/gtest.h>

#include <chrono>
#include <cstdio>
#include <filesystem>
#include <string>
#include <thread>
#include <utility>
#include <vector>

#include <nlohmann/json.hpp>

#include "base/station_process.h"
#include "net/ws_client.h"
#include "raw_client.h"

namespace tra::station {
namespace {

using nlohmann::json;
using Clock = std::chrono::steady_clock;

std::string request_for(std::uint16_t port, const std::string& target) {
  return "GET " + target + " HTTP/1.1\r\nHost: 127.0.0.1:" + std::to_string(port) + "\r\n\r\n";
}

json health(std::uint16_t port) {
  return json::parse(http_request("127.0.0.1", port, "/api/health").body);
}

// binary frames a reading viewer gets in `seconds`
int frames_in(WsClient& viewer, double seconds) {
  int frames = 0;
  const auto end = Clock::now() + std::chrono::duration<double>(seconds);
  while (Clock::now() < end) {
    const auto m = viewer.read(std::chrono::milliseconds(500));
    if (m && m->binary) ++frames;
    if (viewer.closed()) break;
  }
  return frames;
}

TEST(ServerLimitsTest, HalfOpenSilentAndIdleConnectionsAreClosedAtTheirTimeouts) {
  const auto recordings = fresh_dir("server-timeouts");
  StationProcess station(
      STATION_BINARY,
      {"--scene", "drawer", "--recordings", recordings.string(), "--stream-size", "160x120",
       "--header-timeout", "1", "--body-timeout", "1.5", "--idle-timeout", "3", "--max-connections",
       "1000", "--max-connections-per-address", "1000"});
  const std::uint16_t port = station.port();

  // slowloris: many connections with half a request line each, all closed at the header time-out
  std::vector<RawClient> half_open;
  for (int i = 0; i < 300; ++i) {
    half_open.emplace_back(port);
    half_open.back().send("GET /api/hea");
  }
  const RawClient silent(port);
  double after = 0;
  ASSERT_TRUE(half_open.front().read_until_closed(5.0, &after)) << "a half request line stayed open";
  EXPECT_GE(after, 0.5);
  for (const RawClient& client : half_open) {
    ASSERT_TRUE(client.read_until_closed(3.0)) << "not every half-open connection was closed";
  }
  EXPECT_TRUE(silent.read_until_closed(3.0)) << "a connection that sends nothing stayed open";
  const auto released_by = Clock::now() + std::chrono::seconds(2);
  while (health(port)["connections"] != 1 && Clock::now() < released_by) {
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
  }
  EXPECT_EQ(health(port)["connections"], 1) << "only the health request itself is open";

  // a body that stops coming is closed at the body time-out
  const RawClient slow_body(port);
  slow_body.send("POST /api/episodes/x/scores HTTP/1.1\r\nHost: 127.0.0.1\r\n"
                 "Content-Type: application/json\r\nContent-Length: 40\r\n\r\n{\"lab");
  ASSERT_TRUE(slow_body.read_until_closed(4.0, &after)) << "a stalled body stayed open";
  EXPECT_GE(after, 1.0);

  // a kept-alive connection is answered, then waits for its next request up to the idle time-out
  const RawClient kept(port);
  kept.send(request_for(port, "/api/health"));
  const auto answered = kept.read_until_closed(1.5);
  EXPECT_FALSE(answered) << "a kept-alive connection closed after one request";
  kept.send(request_for(port, "/api/health"));  // within the idle time: served
  const auto idle_closed = kept.read_until_closed(6.0, &after);
  ASSERT_TRUE(idle_closed) << "an idle kept-alive connection stayed open";
  EXPECT_NE(idle_closed->find("HTTP/1.1 200"), std::string::npos) << *idle_closed;
  EXPECT_GE(after, 2.0);
  std::printf("closed: half request line at its header time-out, idle keep-alive after %.1f s\n", after);
  std::filesystem::remove_all(recordings);
}

TEST(ServerLimitsTest, ADeadWebSocketPeerIsDroppedAndALiveOneStays) {
  const auto recordings = fresh_dir("server-ws-timeout");
  StationProcess station(STATION_BINARY, {"--scene", "drawer", "--recordings", recordings.string(),
                                          "--stream-size", "160x120", "--fps", "10",
                                          "--ws-timeout", "2"});
  const std::uint16_t port = station.port();
  WsClient live("127.0.0.1", port);
  ASSERT_TRUE(live.wait_event("welcome", std::chrono::seconds(5)));
  // a peer that upgrades and then never reads nor answers a ping
  const RawClient dead(port);
  dead.send("GET /ws HTTP/1.1\r\nHost: 127.0.0.1\r\nUpgrade: websocket\r\nConnection: Upgrade\r\n"
            "Sec-WebSocket-Key: dGhlIHNhbXBsZSBub25jZQ==\r\nSec-WebSocket-Version: 13\r\n\r\n");
  const auto joined_by = Clock::now() + std::chrono::seconds(5);
  while (health(port)["viewers"] != 2 && Clock::now() < joined_by) frames_in(live, 0.1);
  ASSERT_EQ(health(port)["viewers"], 2);
  // the live viewer keeps reading (and so answers pings) for three time-outs
  const int frames = frames_in(live, 6.0);
  EXPECT_FALSE(live.closed()) << "a viewer that answers pings was dropped";
  EXPECT_GT(frames, 3) << "the live viewer stopped getting frames";
  EXPECT_EQ(health(port)["viewers"], 1) << "the dead peer was not dropped within 3 time-outs";
  std::filesystem::remove_all(recordings);
}

TEST(ServerLimitsTest, PastTheConnectionLimitANewClientGets503AndViewersKeepTheirFrameRate) {
  const auto recordings = fresh_dir("server-connection-limit");
  StationProcess station(STATION_BINARY, {"--scene", "drawer", "--recordings", recordings.string(),
                                          "--stream-size", "160x120", "--fps", "10",
                                          "--max-connections", "6", "--header-timeout", "60"});
  const std::uint16_t port = station.port();
  WsClient viewer("127.0.0.1", port);
  ASSERT_TRUE(viewer.wait_event("welcome", std::chrono::seconds(5)));
  frames_in(viewer, 1.0);  // the stream settles
  const int before = frames_in(viewer, 3.0);
  std::vector<RawClient> idle;
  for (int i = 0; i < 5; ++i) idle.emplace_back(port);  // six open with the viewer
  const auto refused_by = Clock::now() + std::chrono::seconds(5);
  HttpResult busy;
  do {  // the station counts a connection once it has accepted it
    busy = http_request("127.0.0.1", port, "/api/health");
  } while (busy.status != 503 && Clock::now() < refused_by);
  EXPECT_EQ(busy.status, 503) << busy.body;
  EXPECT_NE(busy.body.find("limit of 6 open connections"), std::string::npos) << busy.body;
  const int during = frames_in(viewer, 3.0);
  std::printf("viewer frames in 3 s: %d before the limit, %d at it\n", before, during);
  // loaded CI cores make 3 s windows jitter; starving the viewer would cost far more than half
  EXPECT_GE(during, before / 2) << "the viewer slowed down at the connection limit";
  idle.clear();
  const auto freed_by = Clock::now() + std::chrono::seconds(5);
  int status = 0;
  do {
    status = http_request("127.0.0.1", port, "/api/health").status;
  } while (status != 200 && Clock::now() < freed_by);
  EXPECT_EQ(status, 200) << "closed connections did not free their slots";
  std::filesystem::remove_all(recordings);
}

TEST(ServerLimitsTest, BadLimitFlagsAreRefusedNamingThem) {
  const auto recordings = fresh_dir("server-limit-flags");
  for (const auto& [flags, expected] :
       std::vector<std::pair<std::string, std::string>>{{"--header-timeout 0", "--header-timeout"},
                                                        {"--ws-timeout soon", "--ws-timeout"},
                                                        {"--max-connections 0", "--max-connections"}}) {
    const auto [status, output] = run_command(std::string(STATION_BINARY) + " serve " + flags +
                                              " --recordings " + recordings.string());
    EXPECT_EQ(status, 2) << flags << ": " << output;
    EXPECT_NE(output.find(expected), std::string::npos) << output;
  }
  std::filesystem::remove_all(recordings);
}

}  // namespace
}  // namespace tra::station
