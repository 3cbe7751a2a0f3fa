// Who the station answers: Host names (DNS rebinding), cross-site writes, foreign WebSocket
// pages, and the token a station off loopback makes for itself. The rules as functions, then a
// real `station serve` refusing the attacks of issue 11.

#include <gtest/gtest.h>

#include <chrono>
#include <filesystem>
#include <regex>
#include <string>

#include <nlohmann/json.hpp>

#include "base/station_process.h"
#include "net/request_guard.h"
#include "net/ws_client.h"

namespace tra::station {
namespace {

using nlohmann::json;
using std::chrono::seconds;

TEST(RequestGuard, HostNamesLoseTheirPortAndBracketsAndMalformedOnesAreNone) {
  EXPECT_EQ(host_name_of("LocalHost:8080"), "localhost");
  EXPECT_EQ(host_name_of("127.0.0.1"), "127.0.0.1");
  EXPECT_EQ(host_name_of("[::1]:80"), "::1");
  EXPECT_EQ(host_name_of(" lab-pc.example "), "lab-pc.example");
  for (const char* bad : {"", ":80", "a:b", "evil.example:80:80", "[::1", "[nothost]:1", "a b",
                          "x/y", "host:123456"}) {
    EXPECT_EQ(host_name_of(bad), std::nullopt) << "'" << bad << "'";
  }
}

TEST(RequestGuard, OnlyLoopbackNamesIpLiteralsTheMachineAndAllowedNamesAreAnswered) {
  const HostAllowList hosts("0.0.0.0", {"Robot-Lab.example"}, "benchpc");
  for (const char* ok : {"127.0.0.1:8080", "localhost:8080", "app.localhost", "[::1]:8080",
                         "10.1.2.3:8080", "benchpc:8080", "robot-lab.example", "ROBOT-LAB.EXAMPLE:1"}) {
    EXPECT_TRUE(hosts.allows(ok)) << ok;
  }
  for (const char* refused : {"evil.example:8080", "localhost.evil.example", "benchpc.evil",
                              ".localhost", "", "127.0.0.1:x"}) {
    EXPECT_FALSE(hosts.allows(refused)) << refused;
  }
  // a station bound to a name answers to it
  EXPECT_TRUE(HostAllowList("station.lab", {}, "").allows("station.lab:9000"));
}

TEST(RequestGuard, AWriteNeedsJsonAndItsOwnOrigin) {
  EXPECT_EQ(cross_site_refusal("GET", "", "http://evil.example", "127.0.0.1:80", "http"),
            std::nullopt)
      << "reads are not writes (and get no CORS headers)";
  EXPECT_EQ(cross_site_refusal("POST", "application/json", "", "127.0.0.1:80", "http"), std::nullopt)
      << "a client that is not a browser sends no Origin";
  EXPECT_EQ(cross_site_refusal("POST", "Application/JSON; charset=utf-8", "http://127.0.0.1:80",
                               "127.0.0.1:80", "http"),
            std::nullopt);
  const auto plain = cross_site_refusal("POST", "text/plain", "", "127.0.0.1:80", "http");
  ASSERT_TRUE(plain);
  EXPECT_NE(plain->find("needs Content-Type: application/json, not 'text/plain'"), std::string::npos)
      << *plain;
  EXPECT_TRUE(cross_site_refusal("DELETE", "", "", "127.0.0.1:80", "http"));
  const auto foreign =
      cross_site_refusal("POST", "application/json", "http://evil.example", "127.0.0.1:80", "http");
  ASSERT_TRUE(foreign);
  EXPECT_NE(foreign->find("origin 'http://evil.example'"), std::string::npos) << *foreign;
  EXPECT_TRUE(cross_site_refusal("POST", "application/json", "https://127.0.0.1:80", "127.0.0.1:80",
                                 "http"))
      << "another scheme is another origin";
  EXPECT_EQ(websocket_origin_refusal("", "127.0.0.1:80", "http"), std::nullopt);
  EXPECT_TRUE(websocket_origin_refusal("http://evil.example", "127.0.0.1:80", "http"));
}

// the attacks issue 11 found, against a real station on loopback
class ServerGuardTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    recordings_ = new std::filesystem::path(fresh_dir("server-guard"));
    station_ = new StationProcess(STATION_BINARY, {"--scene", "drawer", "--recordings",
                                                   recordings_->string(), "--stream-size", "160x120",
                                                   "--allow-host", "station.lab.example"});
  }
  static void TearDownTestSuite() {
    delete station_;
    std::filesystem::remove_all(*recordings_);
    delete recordings_;
  }
  static HttpResult request(const std::string& target, const std::string& method,
                            const std::string& body, std::map<std::string, std::string> headers) {
    return http_request("127.0.0.1", station_->port(), target, method, body, headers);
  }
  static std::string own_host() { return "127.0.0.1:" + std::to_string(station_->port()); }

  static std::filesystem::path* recordings_;
  static StationProcess* station_;
};
std::filesystem::path* ServerGuardTest::recordings_ = nullptr;
StationProcess* ServerGuardTest::station_ = nullptr;

TEST_F(ServerGuardTest, ACrossSiteScoreIsRefusedBeforeItIsRead) {
  const std::string target = "/api/episodes/x/scores", body = R"({"label": "fail"})";
  const HttpResult attack = request(target, "POST", body,
                                    {{"Origin", "http://evil.example"}, {"Content-Type", "text/plain"}});
  EXPECT_EQ(attack.status, 403) << attack.body;
  EXPECT_NE(attack.body.find("application/json"), std::string::npos) << attack.body;
  const HttpResult json_from_elsewhere =
      request(target, "POST", body, {{"Origin", "http://evil.example"}});
  EXPECT_EQ(json_from_elsewhere.status, 403) << json_from_elsewhere.body;
  EXPECT_NE(json_from_elsewhere.body.find("evil.example"), std::string::npos);
  // the station's own page gets through to the handler, which finds no episode x
  const HttpResult own = request(target, "POST", body, {{"Origin", "http://" + own_host()}});
  EXPECT_EQ(own.status, 404) << own.body;
  const HttpResult read = request("/api/health", "GET", "", {{"Origin", "http://evil.example"}});
  EXPECT_EQ(read.status, 200);
  EXPECT_EQ(read.headers.count("access-control-allow-origin"), 0u) << "no CORS for foreign pages";
}

TEST_F(ServerGuardTest, AForeignHostIsRefusedOverHttpAndTheWebSocket) {
  const std::string port = std::to_string(station_->port());
  const HttpResult rebound = request("/api/health", "GET", "", {{"Host", "evil.example:" + port}});
  EXPECT_EQ(rebound.status, 403) << rebound.body;
  EXPECT_NE(rebound.body.find("Host 'evil.example:" + port + "'"), std::string::npos) << rebound.body;
  EXPECT_EQ(request("/", "GET", "", {{"Host", "evil.example:" + port}}).status, 403);
  EXPECT_EQ(request("/api/health", "GET", "", {{"Host", "localhost:" + port}}).status, 200);
  EXPECT_EQ(request("/api/health", "GET", "", {{"Host", "station.lab.example:" + port}}).status, 200)
      << "--allow-host names are answered";
  const std::map<std::string, std::string> upgrade = {{"Upgrade", "websocket"},
                                                      {"Connection", "Upgrade"},
                                                      {"Sec-WebSocket-Key", "dGhlIHNhbXBsZSBub25jZQ=="},
                                                      {"Sec-WebSocket-Version", "13"}};
  auto with = [&](std::map<std::string, std::string> headers, const std::string& name,
                  const std::string& value) {
    headers[name] = value;
    return headers;
  };
  EXPECT_EQ(request("/ws", "GET", "", with(upgrade, "Host", "evil.example:" + port)).status, 403);
  EXPECT_EQ(request("/ws", "GET", "", with(upgrade, "Origin", "http://evil.example")).status, 403);
  EXPECT_THROW(WsClient("127.0.0.1", station_->port(), "/ws", "http://evil.example"),
               std::runtime_error);
  WsClient own("127.0.0.1", station_->port(), "/ws", "http://" + own_host());
  EXPECT_TRUE(own.wait_event("welcome", seconds(5)));
}

TEST(ServerTokenOffLoopback, AStationOnAllInterfacesMakesATokenAndPrintsTheUrlThatCarriesIt) {
  const auto recordings = fresh_dir("server-token-generated");
  StationProcess station(STATION_BINARY, {"--scene", "drawer", "--recordings", recordings.string(),
                                          "--stream-size", "160x120", "--host", "0.0.0.0"});
  const auto url = station.wait_for_line(std::regex(R"(http://\S+:([0-9]+)/\?token=([0-9a-f]{32}))"));
  ASSERT_TRUE(url) << station.output();
  EXPECT_EQ((*url)[1], std::to_string(station.port()));
  const std::string token = (*url)[2];
  const json health = json::parse(http_request("127.0.0.1", station.port(), "/api/health").body);
  EXPECT_TRUE(health["token_required"].get<bool>());
  EXPECT_TRUE(health["warnings"].empty()) << health.dump();

  WsClient watcher("127.0.0.1", station.port());
  ASSERT_TRUE(watcher.wait_event("welcome", seconds(5)));
  watcher.send_json({{"type", "take_control"}});
  const auto refused = watcher.wait_event("error", seconds(5));
  ASSERT_TRUE(refused);
  EXPECT_NE((*refused)["message"].get<std::string>().find("needs a token"), std::string::npos);

  WsClient operator_client("127.0.0.1", station.port());
  operator_client.send_json({{"type", "hello"}, {"token", token}, {"name", "bob"}});
  operator_client.send_json({{"type", "take_control"}});
  std::optional<json> control;
  do {
    control = operator_client.wait_event("control", seconds(5));
  } while (control && !(*control)["you"].get<bool>());
  EXPECT_TRUE(control) << "the holder of the printed token did not get control";
  std::filesystem::remove_all(recordings);
}

TEST(ServerTokenOffLoopback, NoTokenIsAnExplicitChoiceThatHealthWarnsOf) {
  const auto recordings = fresh_dir("server-no-token");
  StationProcess station(STATION_BINARY, {"--scene", "drawer", "--recordings", recordings.string(),
                                          "--stream-size", "160x120", "--host", "0.0.0.0",
                                          "--no-token"});
  const json health = json::parse(http_request("127.0.0.1", station.port(), "/api/health").body);
  EXPECT_FALSE(health["token_required"].get<bool>());
  ASSERT_EQ(health["warnings"].size(), 1u) << health.dump();
  EXPECT_NE(health["warnings"][0].get<std::string>().find("without a token"), std::string::npos);
  EXPECT_EQ(station.output().find("token="), std::string::npos) << station.output();

  const auto [status, output] = run_command(std::string(STATION_BINARY) +
                                            " serve --no-token --token x --recordings " +
                                            recordings.string());
  EXPECT_EQ(status, 2) << output;
  EXPECT_NE(output.find("--no-token and --token"), std::string::npos) << output;
  const auto [bad_status, bad_output] = run_command(std::string(STATION_BINARY) +
                                                    " serve --allow-host 'a b' --recordings " +
                                                    recordings.string());
  EXPECT_EQ(bad_status, 2) << bad_output;
  EXPECT_NE(bad_output.find("--allow-host: 'a b' is not a host name"), std::string::npos) << bad_output;
  std::filesystem::remove_all(recordings);
}

}  // namespace
}  // namespace tra::station
