// openpi's policy-server protocol on both ends: the msgpack codec against the bytes openpi's
// msgpack_numpy writes, `station policy-serve --protocol openpi` driven by the station's openpi
// client (the actions recorded are the in-process policy's bit for bit), a raw client reading
// the metadata first and an error as a text frame then close 1011, and hostile servers that send
// garbage, hang or fail, each ending its episode with an error that names it, the station
// serving on.

#include <sys/socket.h>

#include <gtest/gtest.h>

#include <atomic>
#include <chrono>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <limits>
#include <mutex>
#include <string>
#include <string_view>
#include <thread>
#include <tuple>
#include <vector>

#include <boost/asio.hpp>
#include <boost/beast.hpp>
#include <boost/beast/websocket.hpp>
#include <nlohmann/json.hpp>

#include "base/station_process.h"
#include "net/ws_client.h"
#include "policies/openpi_protocol.h"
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
namespace websocket = beast::websocket;
using nlohmann::json;
using std::chrono::milliseconds;
using std::chrono::seconds;
using namespace std::string_view_literals;

// The message of `f`'s std::invalid_argument, or "" (a failure) when it throws none.
template <class F>
std::string invalid_argument_of(F f) {
  try {
    f();
  } catch (const std::invalid_argument& e) {
    return e.what();
  }
  ADD_FAILURE() << "no std::invalid_argument";
  return "";
}

// what Python's msgpack.packb(X, default=msgpack_numpy.pack_array) writes, openpi's form
// {"a": np.array([0.5, -1.0], dtype=np.float64)}
constexpr std::string_view kPythonFloats =
    "\x81\xa1\x61\x84\xc4\x0b\x5f\x5f\x6e\x64\x61\x72\x72\x61\x79\x5f\x5f\xc3\xc4\x04\x64\x61\x74"
    "\x61\xc4\x10\x00\x00\x00\x00\x00\x00\xe0\x3f\x00\x00\x00\x00\x00\x00\xf0\xbf\xc4\x05\x64\x74"
    "\x79\x70\x65\xa3\x3c\x66\x38\xc4\x05\x73\x68\x61\x70\x65\x91\x02"sv;
// {"actions": np.array([[0.25, 0, 0, 0, 0, 0, 1]], dtype=np.float32)}
constexpr std::string_view kPythonChunk =
    "\x81\xa7\x61\x63\x74\x69\x6f\x6e\x73\x84\xc4\x0b\x5f\x5f\x6e\x64\x61\x72\x72\x61\x79\x5f\x5f"
    "\xc3\xc4\x04\x64\x61\x74\x61\xc4\x1c\x00\x00\x80\x3e\x00\x00\x00\x00\x00\x00\x00\x00\x00\x00"
    "\x00\x00\x00\x00\x00\x00\x00\x00\x00\x00\x00\x00\x80\x3f\xc4\x05\x64\x74\x79\x70\x65\xa3\x3c"
    "\x66\x34\xc4\x05\x73\x68\x61\x70\x65\x92\x01\x07"sv;
// np.array([[[1, 2, 3], [250, 251, 252]]], dtype=np.uint8)
constexpr std::string_view kPythonImage =
    "\x84\xc4\x0b\x5f\x5f\x6e\x64\x61\x72\x72\x61\x79\x5f\x5f\xc3\xc4\x04\x64\x61\x74\x61\xc4\x06"
    "\x01\x02\x03\xfa\xfb\xfc\xc4\x05\x64\x74\x79\x70\x65\xa3\x7c\x75\x31\xc4\x05\x73\x68\x61\x70"
    "\x65\x93\x01\x02\x03"sv;

json ndarray(const std::string& dtype, const json& shape, std::size_t bytes) {
  return {{"__ndarray__", true},
          {"data", json::binary(std::vector<std::uint8_t>(bytes))},
          {"dtype", dtype},
          {"shape", shape}};
}

TEST(OpenpiCodecTest, ArraysPackAsOpenpisMsgpackNumpyWritesThemAndReadBack) {
  // byte for byte what openpi's Python packs, so that its unpackb makes numpy arrays of them
  EXPECT_EQ(openpi::pack({{"a", openpi::ndarray_of_values({0.5, -1.0})}}), kPythonFloats);
  EXPECT_EQ(openpi::pack(openpi::ndarray_of_image({2, 1, {1, 2, 3, 250, 251, 252}})), kPythonImage);
  const openpi::Values floats = openpi::values_of(openpi::unpack(kPythonFloats)["a"]);
  EXPECT_EQ(floats.values, std::vector<double>({0.5, -1.0}));
  EXPECT_EQ(floats.shape, std::vector<std::int64_t>({2}));
  const sim::Image image = openpi::image_of(openpi::unpack(kPythonImage));
  EXPECT_EQ(image.width, 2);
  EXPECT_EQ(image.height, 1);
  EXPECT_EQ(image.rgb, std::vector<std::uint8_t>({1, 2, 3, 250, 251, 252}));
  // an action chunk of float32, its first row taken
  const std::array<double, 7> action = openpi::action_of(openpi::unpack(kPythonChunk));
  EXPECT_EQ(action, (std::array<double, 7>{0.25, 0, 0, 0, 0, 0, 1}));
  // keys outside an ndarray stay str; a msgpack list of numbers is read too
  const std::string packed = openpi::pack({{"prompt", "open"}, {"n", {1, 2.5}}});
  EXPECT_EQ(packed.find('\xc4'), std::string::npos) << openpi::hex_excerpt(packed, 64);
  EXPECT_EQ(openpi::values_of(openpi::unpack(packed)["n"]).values, std::vector<double>({1, 2.5}));
}

TEST(OpenpiCodecTest, BytesThatAreNotMsgpackAreRefusedSayingWhere) {
  std::string deep(100000, '\x91');  // a list in a list in ... : no stack is spent on it
  deep += '\xc0';
  for (const auto& [bytes, wanted] : std::vector<std::pair<std::string, std::string>>{
           {"\xc1garbage", "not msgpack: the byte 0xc1, which begins no msgpack type at byte 0"},
           {"\xa5"
            "ab",
            "not msgpack: a value running past the end at byte 0"},
           {"\xdd\xff\xff\xff\xff\x01", "a value running past the end at byte 6"},
           {"\x81\x01\x02", "a map key that is neither str nor bin at byte 1"},
           {"\xc0\xc0", "1 bytes after the message's end at byte 1"},
           {"", "a value running past the end at byte 0"},
           {deep, "nesting deeper than 64 maps and arrays at byte 64"}}) {
    const std::string error = invalid_argument_of([&] { openpi::unpack(bytes); });
    EXPECT_NE(error.find(wanted), std::string::npos) << openpi::hex_excerpt(bytes) << ": " << error;
  }
  EXPECT_EQ(openpi::hex_excerpt("\xc1\xff"
                                "a"),
            "c1 ff 61");
}

TEST(OpenpiCodecTest, BadNdarraysAreRefusedNamingWhatIsWrong) {
  for (const auto& [array, wanted] : std::vector<std::pair<json, std::string>>{
           {ndarray("<f4", {2, 2, 3}, 48), "an image of dtype |u1, not <f4"},
           {ndarray("<i8", json::array({2}), 16),
            "an ndarray of dtype '<i8' (the station reads |u1, <f4 and <f8)"},
           {ndarray("|u1", {2, 2, 3}, 11),
            "shape [2, 2, 3] and dtype |u1 whose data is 11 bytes, not 12"},
           {ndarray("|u1", {1, 1, 1, 1, 1, 1, 1, 1, 3}, 3),
            "an ndarray of 9 dimensions, more than 8"},
           {ndarray("|u1", json::array({2305843009213693952LL}), 0),
            "an ndarray of more than 67108864 elements"},
           {ndarray("|u1", {4294967296LL, 4294967296LL, 3}, 0), "more than 67108864 elements"},
           {ndarray("|u1", {-1, 2, 3}, 0), "shape is not whole numbers"},
           {ndarray("|u1", {2, 2}, 4),
            "an image of shape [H, W, 3] (at most 4096 a side), not [2, 2]"},
           {ndarray("|u1", {1, 5000, 3}, 15000), "not [1, 5000, 3]"},
           {json{{"__ndarray__", true}, {"data", "abc"}, {"dtype", "|u1"}, {"shape", {1, 1, 3}}},
            "an ndarray whose \"data\" is a msgpack str, not bin"},
           {json::array({1, 2}),
            "expected an ndarray {\"__ndarray__\": true, \"data\", \"dtype\", "
            "\"shape\"}, not a msgpack array"}}) {
    const std::string error = invalid_argument_of([&] { openpi::image_of(array); });
    EXPECT_NE(error.find(wanted), std::string::npos) << array.dump() << ": " << error;
  }
  EXPECT_NE(invalid_argument_of([] {
              openpi::values_of(ndarray("|u1", json::array({4}), 4));
            }).find("an array of dtype <f4 or <f8, not |u1"),
            std::string::npos);
  EXPECT_NE(invalid_argument_of([] {
              openpi::values_of(ndarray("<f8", json::array({2}), 12));
            }).find("whose data is 12 bytes, not 16"),
            std::string::npos);
}

openpi::Observation sample_observation() {
  openpi::Observation o;
  o.image = sim::Image{2, 2, std::vector<std::uint8_t>(12, 7)};
  o.wrist_image = sim::Image{1, 1, {1, 2, 3}};
  o.state = {0.3, 0.01, 0.15, 0.1, -0.2, 0.3, 1.0};
  o.object_state = std::vector<double>{0.5, -0.25, 0.125};
  o.prompt = "open the drawer";
  return o;
}

TEST(OpenpiCodecTest, ObservationsRoundTripAndABadOneNamesItsKey) {
  const openpi::Observation sent = sample_observation();
  const json message = openpi::unpack(openpi::pack(openpi::observation_message(sent)));
  EXPECT_EQ(message["observation/state"]["dtype"], "<f8") << "the proprio exactly as measured";
  const openpi::Observation read = openpi::observation_of(message);
  EXPECT_EQ(read.state, sent.state);
  EXPECT_EQ(read.image->rgb, sent.image->rgb);
  EXPECT_EQ(read.wrist_image->rgb, sent.wrist_image->rgb);
  EXPECT_EQ(*read.object_state, *sent.object_state);
  EXPECT_EQ(read.prompt, "open the drawer");
  EXPECT_FALSE(read.goal_state);

  openpi::Observation goal = sent;
  goal.prompt.clear();
  goal.goal_state = std::array<double, 7>{0.4, 0, 0.2, 0, 0, 0, 0};
  goal.goal_image = sim::Image{1, 1, {9, 9, 9}};
  goal.goal_object_state = std::vector<double>{1, 2, 3};
  const json goal_message = openpi::observation_message(goal);
  EXPECT_FALSE(goal_message.contains("prompt"));
  const openpi::Observation goal_read =
      openpi::observation_of(openpi::unpack(openpi::pack(goal_message)));
  EXPECT_EQ(*goal_read.goal_state, *goal.goal_state);
  EXPECT_EQ(goal_read.goal_image->rgb, goal.goal_image->rgb);
  EXPECT_EQ(*goal_read.goal_object_state, *goal.goal_object_state);
  EXPECT_NE(openpi::conditioning_key(goal_read), openpi::conditioning_key(read));
  openpi::Observation other_goal = goal_read;
  (*other_goal.goal_object_state)[2] = 3.5;
  EXPECT_NE(openpi::conditioning_key(other_goal), openpi::conditioning_key(goal_read));

  const auto with = [&](const char* key, const json& value) {
    json m = openpi::observation_message(sent);
    if (value.is_null()) {
      m.erase(key);
    } else {
      m[key] = value;
    }
    return m;
  };
  const double nan = std::numeric_limits<double>::quiet_NaN();
  for (const auto& [bad, wanted] : std::vector<std::pair<json, std::string>>{
           {with("observation/state", openpi::ndarray_of_values({1, 2, 3, 4, 5, 6})),
            "'observation/state': an array of shape [7] (x y z roll pitch yaw gripper), not [6]"},
           {with("observation/state", openpi::ndarray_of_values({0, 0, nan, 0, 0, 0, 1})),
            "'observation/state': component 2 is not finite"},
           {with("observation/state", nullptr), "'observation/state' is missing"},
           {with("observation/image", ndarray("<f4", {2, 2, 3}, 48)),
            "'observation/image': an image of dtype |u1, not <f4"},
           {with("observation/object_state", ndarray("<f8", json::array({3}), 20)),
            "'observation/object_state': an ndarray of shape [3] and dtype <f8 whose data is 20 "
            "bytes"},
           {with("prompt", nullptr), "an observation without its conditioning: \"prompt\""},
           {with("prompt", 7), "'prompt': an instruction must be a msgpack str, not a msgpack int"},
           {with("prompt", "open \xff"), "'prompt' is not UTF-8"},
           {with("goal/image", openpi::ndarray_of_image({1, 1, {0, 0, 0}})),
            "both a \"prompt\" and a goal"},
           {json::array({1}), "an observation must be a msgpack map, not a msgpack array"}}) {
    const std::string error = invalid_argument_of([&] { openpi::observation_of(bad); });
    EXPECT_NE(error.find(wanted), std::string::npos) << wanted << ": " << error;
  }
}

TEST(OpenpiCodecTest, AnActionIsSevenFiniteNumbersOrTheFirstRowOfAChunk) {
  const std::vector<double> row = {0.01, 0, 0, 0, 0, 0, 1};
  std::vector<double> chunk = row;
  for (int r = 1; r < 4; ++r) chunk.insert(chunk.end(), {0.02 * r, 0, 0, 0, 0, 0, 0});
  json chunk_array = openpi::ndarray_of_values(chunk);
  chunk_array["shape"] = {4, 7};
  EXPECT_EQ(openpi::action_of({{"actions", chunk_array}}),
            (std::array<double, 7>{0.01, 0, 0, 0, 0, 0, 1}));
  const json answer =
      openpi::unpack(openpi::pack(openpi::action_message({0.01, 0, 0, 0, 0, 0, 1}, 2.5)));
  EXPECT_EQ(answer["server_timing"]["infer_ms"], 2.5);
  EXPECT_EQ(openpi::action_of(answer), (std::array<double, 7>{0.01, 0, 0, 0, 0, 0, 1}));

  json wide = openpi::ndarray_of_values(std::vector<double>(6, 0));
  wide["shape"] = {3, 2};
  for (const auto& [bad, wanted] : std::vector<std::pair<json, std::string>>{
           {{{"actions", openpi::ndarray_of_values({0.1, 0.2})}},
            "actions of shape [2], not [7] or [H, 7]"},
           {{{"actions", wide}}, "actions of shape [3, 2], not [7] or [H, 7]"},
           {{{"actions", openpi::ndarray_of_values({0, 0, 0, std::nan(""), 0, 0, 1})}},
            "an action whose component 3 is not finite"},
           {{{"actions", openpi::ndarray_of_values({0, 0, 0, 0, 0, 0, 2})}},
            "a gripper command of 2.0, outside [0, 1]"},
           {{{"actions", ndarray("|u1", json::array({7}), 7)}},
            "an array of dtype <f4 or <f8, not |u1"},
           {{{"action", row}}, "a map without \"actions\" (its keys: action)"},
           {json::array({1, 2}), "a msgpack array, not a map with \"actions\""}}) {
    const std::string error = invalid_argument_of([&] { openpi::action_of(bad); });
    EXPECT_NE(error.find(wanted), std::string::npos) << wanted << ": " << error;
  }
  EXPECT_NO_THROW(openpi::check_metadata(json::object()));  // openpi's own may say anything
  EXPECT_NE(invalid_argument_of([] {
              openpi::check_metadata({{"action_dim", 8}});
            }).find("metadata saying \"action_dim\": 8, where the station acts in 7"),
            std::string::npos);
  EXPECT_NE(invalid_argument_of([] {
              openpi::check_metadata("hello");
            }).find("metadata that is a msgpack str, not a map"),
            std::string::npos);
}

TEST(OpenpiCodecTest, SpecsTakeAWebSocketUrl) {
  const RemotePolicyOptions o =
      parse_remote_policy("openpi:ws://gpu-box:8000/pi0,name=pi0,timeout=2.5,retries=1,image=224");
  EXPECT_EQ(o.protocol, "openpi");
  EXPECT_EQ(o.host, "gpu-box");
  EXPECT_EQ(o.port, 8000);
  EXPECT_EQ(o.base, "/pi0");
  EXPECT_EQ(o.name, "pi0");
  EXPECT_EQ(o.timeout, milliseconds(2500));
  EXPECT_EQ(o.retries, 1);
  EXPECT_EQ(o.image_size, 224);
  EXPECT_EQ(keeps_sessions(o), true) << "each observation carries its conditioning";
  for (const auto& [spec, wanted] : std::vector<std::pair<std::string, std::string>>{
           {"openpi:http://x:8000", "the URL must begin with ws://"},
           {"openpi:wss://x:8000", "wss is not supported"},
           {"octo:ws://x:8000", "the URL must begin with http://"},
           {"openpi:ws://x:80000", "outside 1..65535"}}) {
    const std::string error = invalid_argument_of([&] { parse_remote_policy(spec); });
    EXPECT_NE(error.find(wanted), std::string::npos) << spec << ": " << error;
  }
}

// An openpi server that misbehaves once a client has its metadata: "garbage" answers bytes that
// are not msgpack, "array" a msgpack list, "short" an action of two numbers, "nan" one with a
// NaN, "hang" nothing ever, "error" a text frame (a traceback) then close 1011, "chunk" good
// action chunks [4, 7] (keeping the last observation); "dim" sends metadata of action_dim 8 and
// "text-metadata" an error instead of its metadata.
class HostileOpenpiServer {
 public:
  explicit HostileOpenpiServer(std::string mode)
      : mode_(std::move(mode)), acceptor_(io_, {asio::ip::make_address("127.0.0.1"), 0}) {
    thread_ = std::thread([this] { serve(); });
  }
  ~HostileOpenpiServer() {
    stopping_ = true;
    {  // a blocking accept does not see the acceptor close: wake it with a connection
      asio::ip::tcp::socket wake(io_);
      beast::error_code ignored;
      wake.connect({asio::ip::make_address("127.0.0.1"), port()}, ignored);
    }
    thread_.join();
    {  // a handler blocked reading a client still connected
      std::lock_guard<std::mutex> lock(mutex_);
      for (const int fd : open_) ::shutdown(fd, SHUT_RDWR);
    }
    for (std::thread& t : handlers_) t.join();
  }
  std::uint16_t port() const { return acceptor_.local_endpoint().port(); }
  std::string url() const { return "ws://127.0.0.1:" + std::to_string(port()); }
  int connections() const { return connections_; }
  json last_observation() {
    std::lock_guard<std::mutex> lock(mutex_);
    return last_;
  }

 private:
  void serve() {
    while (!stopping_) {
      beast::error_code error;
      asio::ip::tcp::socket socket(io_);
      acceptor_.accept(socket, error);
      if (error || stopping_) return;
      {
        std::lock_guard<std::mutex> lock(mutex_);
        open_.push_back(socket.native_handle());
      }
      ++connections_;
      handlers_.emplace_back(
          [this, socket = std::move(socket)]() mutable { answer(std::move(socket)); });
    }
  }
  void answer(asio::ip::tcp::socket socket) {
    websocket::stream<asio::ip::tcp::socket> ws(std::move(socket));
    beast::error_code error;
    ws.accept(error);
    if (error) return;
    if (mode_ == "text-metadata") {
      ws.text(true);
      ws.write(asio::buffer(std::string("RuntimeError: no policy loaded")), error);
      ws.close(websocket::close_code::internal_error, error);
      return;
    }
    ws.binary(true);
    const json metadata = mode_ == "dim" ? json{{"action_dim", 8}} : json{{"name", "hostile"}};
    ws.write(asio::buffer(openpi::pack(metadata)), error);
    for (;;) {
      beast::flat_buffer buffer;
      ws.read(buffer, error);
      if (error) return;
      if (mode_ == "hang") {
        while (!stopping_) std::this_thread::sleep_for(milliseconds(20));
        return;
      }
      if (mode_ == "error") {
        ws.text(true);
        ws.write(
            asio::buffer(std::string("Traceback (most recent call last):\n  File \"policy.py\"\n"
                                     "ValueError: the hostile server's own error")),
            error);
        ws.close(websocket::close_code::internal_error, error);
        return;
      }
      std::string reply;
      if (mode_ == "garbage") {
        reply = "\xc1\xff garbage";
      } else if (mode_ == "array") {
        reply = openpi::pack(json::array({1, 2}));
      } else if (mode_ == "short") {
        reply = openpi::pack({{"actions", openpi::ndarray_of_values({0.1, 0.2})}});
      } else if (mode_ == "nan") {
        reply = openpi::pack(
            {{"actions", openpi::ndarray_of_values({0, 0, 0, std::nan(""), 0, 0, 1})}});
      } else {
        {
          std::lock_guard<std::mutex> lock(mutex_);
          last_ = openpi::unpack(beast::buffers_to_string(buffer.data()));
        }
        std::vector<double> chunk;
        for (int r = 0; r < 4; ++r) chunk.insert(chunk.end(), {0.001 * (r + 1), 0, 0, 0, 0, 0, 1});
        json actions = openpi::ndarray_of_values(chunk);
        actions["shape"] = {4, 7};
        reply = openpi::pack({{"actions", actions}, {"server_timing", {{"infer_ms", 1.0}}}});
      }
      ws.write(asio::buffer(reply), error);
      if (error) return;
    }
  }

  std::string mode_;
  asio::io_context io_;
  asio::ip::tcp::acceptor acceptor_;
  std::atomic<bool> stopping_{false};
  std::atomic<int> connections_{0};
  std::mutex mutex_;
  std::vector<int> open_;
  json last_;
  std::vector<std::thread> handlers_;  // the accepting thread's only
  std::thread thread_;
};

class OpenpiTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    dir_ = new fs::path(fresh_dir("openpi"));
    const std::string station = STATION_BINARY;
    const std::string demos = (*dir_ / "demos").string();
    const auto [demos_status, demos_output] = run_command(
        station +
        " demos --scene drawer --tasks training --episodes-per-task 2 --no-frames --out " + demos);
    ASSERT_EQ(demos_status, 0) << demos_output;
    const auto [status, output] = run_command(
        station + " train --method tra --data " + demos +
        " --steps 100 --batch 32 --warmup 0 --log-every 50 --threads 1 --out " + checkpoint());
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

  // an observation of the drawer scene at `seed` conditioned on `prompt`
  static std::string observation(std::uint64_t seed, const std::string& prompt) {
    sim::World world(sim::load_scene("drawer"));
    world.reset(seed);
    openpi::Observation o;
    const sim::Proprio proprio = world.proprio();
    std::copy(proprio.begin(), proprio.end(), o.state.begin());
    o.object_state = sim::object_state(world);
    o.prompt = prompt;
    return openpi::pack(openpi::observation_message(o));
  }

  static fs::path* dir_;
};
fs::path* OpenpiTest::dir_ = nullptr;

TEST_F(OpenpiTest, ThroughPolicyServeOpenpiTheStationActsAsTheInProcessPolicyBitForBit) {
  StationProcess server(STATION_BINARY, {"--protocol", "openpi"}, {"policy-serve", checkpoint()});
  const HttpResult health = http_request("127.0.0.1", server.port(), "/healthz");
  EXPECT_EQ(health.status, 200);
  EXPECT_EQ(health.body, "OK\n");

  const fs::path recordings = *dir_ / "recordings";
  StationProcess station(
      STATION_BINARY, {"--scene", "drawer", "--recordings", recordings.string(), "--stream-size",
                       "160x120", "--speed", "4", "--remote-policy",
                       "openpi:ws://127.0.0.1:" + std::to_string(server.port()) + ",name=pi-tiny"});
  const json listed = json::parse(http_request("127.0.0.1", station.port(), "/api/policies").body);
  ASSERT_EQ(listed.size(), 1u) << listed.dump();
  EXPECT_EQ(listed[0]["method"], "remote:openpi");
  EXPECT_EQ(listed[0]["conditionings"], json({"language", "goal"}));

  policy::set_torch_threads(1);  // as policy-serve runs it
  const auto in_process = policy::Policy::load(checkpoint(), "drawer");
  WsClient ws("127.0.0.1", station.port());
  for (const std::string conditioning : {"language", "goal"}) {
    ws.send_json({{"type", "reset"}, {"task", "open_drawer"}, {"seed", 51}});
    ws.send_json({{"type", "start"},
                  {"driver", "policy"},
                  {"policy", "pi-tiny"},
                  {"conditioning", conditioning},
                  {"goal_task", conditioning == "goal" ? json("open_drawer") : json(nullptr)}});
    std::vector<json> errors;
    const auto recorded = wait(ws, "recorded", seconds(120), &errors);
    ASSERT_TRUE(recorded) << conditioning << ": not recorded; errors: " << json(errors).dump();
    EXPECT_TRUE(errors.empty()) << json(errors).dump();
    const sim::EpisodeRecord record =
        sim::read_episode_file(recordings / ((*recorded)["id"].get<std::string>() + ".h5"));
    EXPECT_EQ(record.summary.driver, "remote:pi-tiny");
    ASSERT_GT(record.actions.size(), 5u);
    if (conditioning == "goal") {
      sim::World goal(sim::load_scene("drawer"));
      const sim::Task task = sim::find_task(goal.scene(), "open_drawer");
      sim::run_expert_episode(goal, task, 51, /*record=*/false);
      in_process->condition_on_goal(goal);
    } else {
      in_process->condition_on_instruction(
          sim::find_task(sim::load_scene("drawer"), "open_drawer").instruction);
    }
    sim::World replica(sim::load_scene("drawer"));
    for (std::size_t t = 0; t < record.actions.size(); ++t) {
      replica.restore_state(record.states[t]);
      const sim::Action chosen = in_process->act(replica);
      for (int i = 0; i < 7; ++i) {
        ASSERT_EQ(chosen[i], record.actions[t][i])
            << conditioning << ": step " << t << ", action[" << i << "]";
      }
    }
  }
}

TEST_F(OpenpiTest, PolicyServeSendsItsMetadataFirstAndAnErrorAsTextThenClose1011) {
  const fs::path token = *dir_ / "openpi-token";
  std::ofstream(token) << "t0ken\n";
  fs::permissions(token, fs::perms::owner_read | fs::perms::owner_write);
  StationProcess server(STATION_BINARY, {"--protocol", "openpi", "--token-file", token.string()},
                        {"policy-serve", checkpoint()});
  EXPECT_EQ(http_request("127.0.0.1", server.port(), "/healthz").status, 200)
      << "a health probe needs no token";
  const HttpResult plain =
      http_request("127.0.0.1", server.port(), "/", "GET", "", {{"Authorization", "Bearer t0ken"}});
  EXPECT_EQ(plain.status, 426) << plain.body;
  WsClient::Options anonymous;
  anonymous.path = "/";
  try {
    WsClient refused("127.0.0.1", server.port(), anonymous);
    ADD_FAILURE() << "a client without the token was let in";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("HTTP 401"), std::string::npos) << e.what();
  }
  WsClient::Options foreign = anonymous;
  foreign.headers["Authorization"] = "Api-Key t0ken";
  foreign.origin = "http://evil.example";
  EXPECT_THROW(WsClient("127.0.0.1", server.port(), foreign), std::runtime_error)
      << "a foreign page may not open the socket";

  // openpi_client's Api-Key: the metadata first, then an action per observation
  WsClient::Options options = anonymous;
  options.headers["Authorization"] = "Api-Key t0ken";
  WsClient client("127.0.0.1", server.port(), options);
  const auto metadata = client.read(seconds(10));
  ASSERT_TRUE(metadata && metadata->binary);
  const json m = openpi::unpack(metadata->data);
  EXPECT_EQ(m["protocol"], "openpi");
  EXPECT_EQ(m["name"], "tiny-tra");
  EXPECT_EQ(m["action_dim"], 7);
  EXPECT_EQ(m["mode"], "state");

  const std::string open = sim::find_task(sim::load_scene("drawer"), "open_drawer").instruction;
  policy::set_torch_threads(1);
  const auto in_process = policy::Policy::load(checkpoint(), "drawer");
  in_process->condition_on_instruction(open);
  sim::World world(sim::load_scene("drawer"));
  world.reset(53);
  const sim::Action expected = in_process->act(world);
  for (int step = 0; step < 2; ++step) {
    client.send_binary(observation(53, open));
    const auto answer = client.read(seconds(10));
    ASSERT_TRUE(answer && answer->binary);
    const json reply = openpi::unpack(answer->data);
    EXPECT_EQ(reply["actions"]["dtype"], "<f8");
    EXPECT_EQ(reply["actions"]["shape"], json::array({7}));
    ASSERT_TRUE(reply["server_timing"]["infer_ms"].is_number()) << reply.dump();
    EXPECT_GE(reply["server_timing"]["infer_ms"].get<double>(), 0.0);
    if (step == 0) {
      EXPECT_EQ(openpi::action_of(reply), expected);
    }
  }

  // a bad observation: the error as text, then close code 1011
  openpi::Observation bad;
  bad.prompt = open;
  json bad_message = openpi::observation_message(bad);
  bad_message["observation/state"] = openpi::ndarray_of_values({1, 2, 3});
  for (const auto& [frame, binary, wanted] :
       std::vector<std::tuple<std::string, bool, std::string>>{
           {openpi::pack(bad_message), true, "'observation/state': an array of shape [7]"},
           {observation(53, open).substr(0, 40), true, "not msgpack: a value running past the end"},
           {"{\"prompt\": \"x\"}", false, "an observation must be a binary frame of msgpack"},
           {openpi::pack(openpi::observation_message(bad)), true,
            "'observation/object_state' is missing (a state checkpoint reads it, 8 values)"}}) {
    WsClient c("127.0.0.1", server.port(), options);
    ASSERT_TRUE(c.read(seconds(10))) << "the metadata";
    if (binary) {
      c.send_binary(frame);
    } else {
      c.send_text(frame);
    }
    const auto error = c.read(seconds(10));
    ASSERT_TRUE(error) << wanted;
    EXPECT_FALSE(error->binary);
    EXPECT_NE(error->data.find(wanted), std::string::npos) << error->data;
    EXPECT_FALSE(c.read(seconds(10))) << "closed after the error";
    EXPECT_TRUE(c.closed());
    EXPECT_EQ(c.close_code(), 1011) << c.close_reason();
  }
  EXPECT_TRUE(server.alive());
  EXPECT_EQ(http_request("127.0.0.1", server.port(), "/healthz").status, 200);
}

TEST_F(OpenpiTest, TheClientSendsOpenpisKeysAndEachBadAnswerIsAnErrorNamingTheServer) {
  HostileOpenpiServer good("chunk");
  const auto client = [](const std::string& url, const std::string& extra = "") {
    return remote_policy(
        parse_remote_policy("openpi:" + url + ",name=hostile,timeout=1,retries=0" + extra));
  };
  sim::World world(sim::load_scene("drawer"));
  world.reset(5);
  {
    const auto pi = client(good.url(), ",image=64");
    pi->condition_on_instruction("open the drawer");
    const sim::Action action = pi->act(world);
    EXPECT_EQ(action, (sim::Action{0.001, 0, 0, 0, 0, 0, 1})) << "the first row of the chunk";
    const json o = good.last_observation();
    EXPECT_EQ(o["observation/image"]["dtype"], "|u1");
    EXPECT_EQ(o["observation/image"]["shape"], json({64, 64, 3}));
    EXPECT_EQ(o["observation/wrist_image"]["shape"], json({64, 64, 3}));
    EXPECT_EQ(o["observation/state"]["dtype"], "<f8");
    const sim::Proprio proprio = world.proprio();
    EXPECT_EQ(openpi::values_of(o["observation/state"]).values,
              std::vector<double>(proprio.begin(), proprio.end()));
    EXPECT_EQ(openpi::values_of(o["observation/object_state"]).values, sim::object_state(world));
    EXPECT_EQ(o["prompt"], "open the drawer");
    pi->act(world);
    EXPECT_EQ(good.connections(), 1) << "one connection an episode";

    sim::World goal(sim::load_scene("drawer"));
    goal.reset(6);
    pi->condition_on_goal(goal);
    pi->act(world);
    EXPECT_EQ(good.connections(), 2) << "a new episode, a new connection";
    const json g = good.last_observation();
    EXPECT_FALSE(g.contains("prompt"));
    EXPECT_EQ(g["goal/image"]["shape"], json({64, 64, 3}));
    const sim::Proprio goal_proprio = goal.proprio();
    EXPECT_EQ(openpi::values_of(g["goal/state"]).values,
              std::vector<double>(goal_proprio.begin(), goal_proprio.end()));
    EXPECT_EQ(openpi::values_of(g["goal/object_state"]).values, sim::object_state(goal));
  }

  HostileOpenpiServer garbage("garbage"), array("array"), short_action("short"), nan("nan"),
      dim("dim"), text_metadata("text-metadata"), error("error"), hang("hang");
  for (const auto& [server, wanted] : std::vector<std::pair<HostileOpenpiServer*, std::string>>{
           {&garbage, "remote policy 'hostile' (" + garbage.url() +
                          "/) answered what is not msgpack: the byte 0xc1, which begins no msgpack "
                          "type at byte 0 (of 10); its first bytes: c1 ff 20"},
           {&array, "answered a msgpack array, not a map with \"actions\""},
           {&short_action, "answered actions of shape [2], not [7] or [H, 7]"},
           {&nan, "answered an action whose component 3 is not finite"},
           {&dim, "sent metadata saying \"action_dim\": 8, where the station acts in 7"},
           {&text_metadata,
            "an observation failed 1 time; the last: the server's error (then "
            "close code 1011): RuntimeError: no policy loaded"},
           {&error,
            "the last: the server's error (then close code 1011): Traceback (most recent "
            "call last):\n  File \"policy.py\"\nValueError: the hostile server's own error"},
           {&hang, "remote policy 'hostile' (" + hang.url() +
                       "/): an observation failed 1 time; the last: no answer within 1000 ms"}}) {
    const auto pi = client(server->url());
    pi->condition_on_instruction("open the drawer");
    const auto asked = std::chrono::steady_clock::now();
    try {
      pi->act(world);
      ADD_FAILURE() << wanted << ": no error";
    } catch (const std::runtime_error& e) {
      EXPECT_NE(std::string(e.what()).find(wanted), std::string::npos) << e.what();
    }
    EXPECT_LT(std::chrono::steady_clock::now() - asked, seconds(3)) << wanted;
  }

  // nothing listening: each try fails at once, and retries reconnect
  const std::uint16_t gone_port = [] {
    HostileOpenpiServer gone("hang");
    return gone.port();
  }();
  const auto unreachable = client("ws://127.0.0.1:" + std::to_string(gone_port), ",retries=2");
  unreachable->condition_on_instruction("open the drawer");
  try {
    unreachable->act(world);
    ADD_FAILURE() << "no error";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find(
                  "an observation failed 3 times; the last: cannot open ws://127.0.0.1:" +
                  std::to_string(gone_port) + "/"),
              std::string::npos)
        << e.what();
  }
  // a retry after the server's error is a new connection
  HostileOpenpiServer fails("error");
  const auto retried = client(fails.url(), ",retries=2");
  retried->condition_on_instruction("open the drawer");
  EXPECT_THROW(retried->act(world), std::runtime_error);
  EXPECT_EQ(fails.connections(), 3);
}

TEST_F(OpenpiTest, InterruptEndsAnObservationInFlightAtOnce) {
  HostileOpenpiServer hang("hang");
  const auto pi = remote_policy(
      parse_remote_policy("openpi:" + hang.url() + ",name=hangs,timeout=30,retries=2"));
  sim::World world(sim::load_scene("drawer"));
  world.reset(5);
  pi->condition_on_instruction("open the drawer");
  std::atomic<std::int64_t> interrupted_at_ns{0};
  std::thread stopper([&] {
    // once the observation is in flight (the server has it), and a little after
    while (hang.connections() == 0) std::this_thread::sleep_for(milliseconds(5));
    std::this_thread::sleep_for(milliseconds(300));
    interrupted_at_ns = std::chrono::duration_cast<std::chrono::nanoseconds>(
                            std::chrono::steady_clock::now().time_since_epoch())
                            .count();
    pi->interrupt();
  });
  try {
    pi->act(world);
    ADD_FAILURE() << "no error";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("remote policy 'hangs' (" + hang.url() +
                                         "/): an observation interrupted (the episode ended)"),
              std::string::npos)
        << e.what();
  }
  const auto returned = std::chrono::steady_clock::now();
  stopper.join();
  const double after_s =
      1e-9 * static_cast<double>(
                 std::chrono::duration_cast<std::chrono::nanoseconds>(returned.time_since_epoch())
                     .count() -
                 interrupted_at_ns.load());
  EXPECT_LT(after_s, 0.2) << "act returned " << after_s << " s after the interrupt";
  EXPECT_EQ(hang.connections(), 1) << "no retry after an interrupt";
  // and the next episode clears it
  HostileOpenpiServer good("chunk");
  const auto next = remote_policy(parse_remote_policy("openpi:" + good.url() + ",name=good"));
  next->interrupt();
  next->condition_on_instruction("open the drawer");
  EXPECT_NO_THROW(next->act(world));
}

TEST_F(OpenpiTest, HostileServersEndTheEpisodeRecordedAndTheStationServesOn) {
  HostileOpenpiServer garbage("garbage"), hangs("hang"), fails("error"), stalls("hang");
  const auto spec = [](const HostileOpenpiServer& server, const char* name,
                       const char* timeout = "1") {
    return "openpi:" + server.url() + ",name=" + name + ",timeout=" + timeout + ",retries=1";
  };
  const fs::path recordings = *dir_ / "hostile-recordings";
  StationProcess station(STATION_BINARY,
                         {"--scene", "drawer", "--recordings", recordings.string(), "--stream-size",
                          "160x120", "--speed", "4", "--remote-policy", spec(garbage, "garbage"),
                          "--remote-policy", spec(hangs, "hangs"), "--remote-policy",
                          spec(fails, "fails"), "--remote-policy", spec(stalls, "stalls", "30")});
  WsClient ws("127.0.0.1", station.port());
  for (const auto& [name, wanted] : std::vector<std::pair<std::string, std::string>>{
           {"garbage", "remote policy 'garbage' (" + garbage.url() +
                           "/) answered what is not msgpack: the byte 0xc1"},
           {"hangs", "remote policy 'hangs' (" + hangs.url() +
                         "/): an observation failed 2 times; the last: no answer within 1000 ms"},
           {"fails", "remote policy 'fails' (" + fails.url() +
                         "/): an observation failed 2 times; the last: the server's error (then "
                         "close code 1011): Traceback"}}) {
    ws.send_json({{"type", "reset"}, {"task", "open_drawer"}, {"seed", 52}});
    ws.send_json(
        {{"type", "start"}, {"driver", "policy"}, {"policy", name}, {"conditioning", "language"}});
    ASSERT_TRUE(wait(ws, "episode_started", seconds(30))) << name;
    std::vector<json> errors;
    const auto ended = wait(ws, "episode_ended", seconds(60), &errors);
    ASSERT_TRUE(ended) << name << ": the episode did not end";
    EXPECT_EQ((*ended)["reason"], "error") << ended->dump();
    const std::string error = (*ended)["error"];
    EXPECT_NE(error.find(wanted), std::string::npos) << name << ": " << error;
    ASSERT_FALSE(errors.empty()) << name << ": no error event";
    const auto recorded = wait(ws, "recorded", seconds(30));
    ASSERT_TRUE(recorded) << name << ": the failed episode was not recorded";
    const sim::EpisodeSummary summary =
        sim::read_episode_summary(recordings / ((*recorded)["id"].get<std::string>() + ".h5"));
    EXPECT_EQ(summary.driver, "remote:" + name);
    EXPECT_EQ(summary.error.value_or(""), error);
    EXPECT_EQ(http_request("127.0.0.1", station.port(), "/api/health").status, 200);
    EXPECT_TRUE(station.alive());
  }
  // stop is answered at once while a server stalls past a long time-out
  ws.send_json({{"type", "start"},
                {"driver", "policy"},
                {"policy", "stalls"},
                {"conditioning", "language"}});
  ASSERT_TRUE(wait(ws, "episode_started", seconds(30)));
  std::this_thread::sleep_for(milliseconds(1000));
  const auto asked = std::chrono::steady_clock::now();
  ws.send_json({{"type", "stop"}});
  const auto ended = wait(ws, "episode_ended", seconds(5));
  ASSERT_TRUE(ended) << "stop was not answered";
  EXPECT_LT(std::chrono::steady_clock::now() - asked, seconds(1));
  EXPECT_EQ((*ended)["reason"], "stopped") << ended->dump();
  EXPECT_TRUE(station.alive());
}

}  // namespace
}  // namespace tra::station
