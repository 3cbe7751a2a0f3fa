// `station bench-stream`: what viewers of a live station get. Starts real stations as child
// processes and measures, over loopback WebSockets, the frames per second delivered to 1 and 8
// viewers while the simulation runs in real time (the scripted expert working through the
// drawer tasks), and the key-to-motion latency: from a teleop command being sent to the first
// frame that shows the end-effector moved. With two checkpoints (--policy A --policy B), also the
// 8 viewers' frame rate while an evaluation job with 2 workers and an arena comparison run
// beside the live session, with the idle rate measured on the same station just before.

#include "bench/bench.h"

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <stdexcept>
#include <thread>
#include <vector>

#include <nlohmann/json.hpp>

#include "base/args.h"
#include "base/station_process.h"
#include "net/ws_client.h"

namespace tra::station {

namespace {

using nlohmann::ordered_json;
using Clock = std::chrono::steady_clock;
using std::chrono::milliseconds;

constexpr const char* kHost = "127.0.0.1";

std::string self_path() { return std::filesystem::read_symlink("/proc/self/exe").string(); }

// each viewer counts the main camera's frames it receives over `seconds`
ordered_json measure_viewers(std::uint16_t port, int viewers, double seconds) {
  std::vector<int> frames(viewers, 0);
  std::vector<std::thread> threads;
  std::atomic<int> ready{0};
  std::atomic<bool> go{false};
  for (int v = 0; v < viewers; ++v) {
    threads.emplace_back([&, v] {
      WsClient ws(kHost, port);
      ++ready;
      // keep reading so nothing queues up; a read that times out ends the client, so be generous
      while (!go) {
        if (!ws.read(milliseconds(5000))) return;
      }
      const auto end = Clock::now() + std::chrono::duration_cast<Clock::duration>(
                                          std::chrono::duration<double>(seconds));
      while (Clock::now() < end) {
        const auto m = ws.read(milliseconds(1000));
        if (!m) break;
        if (m->binary && parse_frame_message(m->data).header["camera"] == "over_shoulder") ++frames[v];
      }
    });
  }
  while (ready < viewers) std::this_thread::sleep_for(milliseconds(10));
  std::this_thread::sleep_for(milliseconds(1000));  // let the stream settle
  go = true;
  for (std::thread& t : threads) t.join();
  std::vector<double> fps;
  for (int f : frames) fps.push_back(f / seconds);
  double sum = 0;
  for (double f : fps) sum += f;
  return {{"viewers", viewers},
          {"mean_fps", sum / viewers},
          {"min_fps", *std::min_element(fps.begin(), fps.end())}};
}

double percentile(std::vector<double> values, double p) {
  std::sort(values.begin(), values.end());
  const double rank = p * (values.size() - 1);
  const std::size_t lo = static_cast<std::size_t>(std::floor(rank));
  const std::size_t hi = std::min(values.size() - 1, lo + 1);
  return values[lo] + (rank - lo) * (values[hi] - values[lo]);
}

ordered_json measure_latency(std::uint16_t port, int trials) {
  WsClient ws(kHost, port);
  ws.send_json({{"type", "take_control"}});
  std::vector<double> latencies_ms;
  std::int64_t seq = 0;
  for (int trial = 0; trial < trials; ++trial) {
    // let the arm come to rest and note where the latest frame shows it
    std::array<double, 3> rest{};
    const auto settle_end = Clock::now() + milliseconds(700);
    while (Clock::now() < settle_end) {
      const auto m = ws.read(milliseconds(700));
      if (!m) throw std::runtime_error("latency: the stream stopped");
      if (!m->binary) continue;
      const FrameMessage f = parse_frame_message(m->data);
      if (f.header["camera"] == "over_shoulder") rest = f.header["ee"].get<std::array<double, 3>>();
    }
    const double dx = trial % 2 == 0 ? 0.02 : -0.02;
    ++seq;
    const auto sent = Clock::now();
    ws.send_json({{"type", "teleop"}, {"seq", seq}, {"action", {dx, 0, 0, 0, 0, 0, 1}}});
    for (;;) {
      const auto m = ws.read(milliseconds(3000));
      if (!m) throw std::runtime_error("latency: no frame showed the motion within 3 s");
      if (!m->binary) continue;
      const FrameMessage f = parse_frame_message(m->data);
      if (f.header["camera"] != "over_shoulder" || f.header["cmd_seq"].get<std::int64_t>() < seq) continue;
      const auto ee = f.header["ee"].get<std::array<double, 3>>();
      if (std::abs(ee[0] - rest[0]) > 0.001) {
        latencies_ms.push_back(std::chrono::duration<double, std::milli>(Clock::now() - sent).count());
        break;
      }
    }
    ws.send_json({{"type", "teleop"}, {"seq", ++seq}, {"action", {0, 0, 0, 0, 0, 0, 1}}});
  }
  return {{"trials", trials},
          {"threshold_m", 0.001},
          {"p50_ms", percentile(latencies_ms, 0.5)},
          {"p95_ms", percentile(latencies_ms, 0.95)},
          {"max_ms", *std::max_element(latencies_ms.begin(), latencies_ms.end())}};
}

// POSTs `body` to the station's API; its JSON answer
nlohmann::json post(std::uint16_t port, const std::string& target, const nlohmann::json& body) {
  const HttpResult r = http_request(kHost, port, target, "POST", body.dump(), {{"Content-Type", "application/json"}});
  if (r.status / 100 != 2) throw std::runtime_error("POST " + target + ": " + std::to_string(r.status) + " " + r.body);
  return nlohmann::json::parse(r.body);
}

nlohmann::json get(std::uint16_t port, const std::string& target) {
  return nlohmann::json::parse(http_request(kHost, port, target).body);
}

// 8 viewers with nothing else running, then while an evaluation job (2 workers) and an arena
// comparison of the two checkpoints run beside the live session
ordered_json measure_under_evaluation(const std::string& binary, const std::vector<std::string>& base_flags,
                                      const std::vector<std::string>& checkpoints, double seconds) {
  std::vector<std::string> flags = base_flags;
  flags.insert(flags.end(), {"--eval-workers", "2"});
  for (const std::string& c : checkpoints) flags.insert(flags.end(), {"--policy", c});
  StationProcess station(binary, flags);
  const nlohmann::json policies = get(station.port(), "/api/policies");
  if (policies.size() < 2) throw std::runtime_error("--policy: give two checkpoints of the scene");
  const std::string scene = policies[0].value("scene", "");
  const std::string task = get(station.port(), "/api/tasks?scene=" + scene)[0]["id"];
  ordered_json out = {{"scene", scene}, {"task", task}, {"viewers", 8}};
  out["idle"] = measure_viewers(station.port(), 8, seconds);
  const nlohmann::json job = post(station.port(), "/api/jobs",
                                  {{"suite", scene + ":" + task},
                                   {"policies", {policies[0]["id"], policies[1]["id"]}},
                                   {"seeds", "1000-1049"},
                                   {"conditioning", "language"}});
  const nlohmann::json comparison = post(station.port(), "/api/arena", {{"scene", scene}, {"task", task}});
  // measured once both run: the job's workers past their start-up, the arena's episodes begun
  for (int i = 0; i < 600 && get(station.port(), "/api/jobs/" + job["id"].get<std::string>())["done"] == 0; ++i) {
    std::this_thread::sleep_for(milliseconds(100));
  }
  const int done_before = get(station.port(), "/api/jobs/" + job["id"].get<std::string>())["done"];
  out["under_evaluation"] = measure_viewers(station.port(), 8, seconds);
  const nlohmann::json after = get(station.port(), "/api/jobs/" + job["id"].get<std::string>());
  out["under_evaluation"]["job_episodes_during"] = after["done"].get<int>() - done_before;
  out["under_evaluation"]["arena_state_after"] = get(station.port(), "/api/arena/" + comparison["id"].get<std::string>())["state"];
  out["fps_ratio_under_evaluation_over_idle"] =
      out["under_evaluation"]["mean_fps"].get<double>() / std::max(1e-9, out["idle"]["mean_fps"].get<double>());
  http_request(kHost, station.port(), "/api/jobs/" + job["id"].get<std::string>(), "DELETE");
  return out;
}

}  // namespace

int run_bench_stream(int argc, char** argv) {
  Args args(argc, argv, 2, {"out", "seconds", "trials", "scene", "policy"}, {"quick", "stream-shadows"});
  const std::vector<std::string> checkpoints = args.texts("policy");
  if (!checkpoints.empty() && checkpoints.size() != 2) {
    throw std::invalid_argument("--policy: give two checkpoints of one scene (the job and the arena run both)");
  }
  const std::string scene = args.text("scene", "drawer");
  std::vector<std::string> shadows;
  if (args.on("stream-shadows")) shadows.push_back("--stream-shadows");
  const bool quick = args.on("quick");
  const double seconds = static_cast<double>(args.integer("seconds", quick ? 3 : 10, 1, 600));
  const int trials = static_cast<int>(args.integer("trials", quick ? 10 : 40, 2, 10000));
  const auto recordings = std::filesystem::temp_directory_path() /
                          ("tra-bench-stream-" + std::to_string(getpid()));
  const std::string binary = self_path();

  ordered_json result;
  result["machine"] = {{"hardware_concurrency", std::thread::hardware_concurrency()}};
  result["stream"] = ordered_json::array();
  for (const char* size : {"256x256", "640x480"}) {
    std::vector<std::string> flags = {"--scene", scene, "--recordings", recordings.string(),
                                      "--stream-size", size, "--autorun", "expert"};
    flags.insert(flags.end(), shadows.begin(), shadows.end());
    StationProcess station(binary, flags);
    ordered_json entry = {{"size", size},
                          {"scene", scene},
                          {"shadows", !shadows.empty()},
                          {"sim", "real time, scripted expert autorun"}};
    for (int viewers : {1, 8}) {
      entry["viewers_" + std::to_string(viewers)] = measure_viewers(station.port(), viewers, seconds);
    }
    result["stream"].push_back(entry);
  }
  {
    std::vector<std::string> flags = {"--scene", scene, "--recordings", recordings.string(),
                                      "--stream-size", "640x480"};
    flags.insert(flags.end(), shadows.begin(), shadows.end());
    StationProcess station(binary, flags);
    result["key_to_motion"] = measure_latency(station.port(), trials);
    result["key_to_motion"]["size"] = "640x480";
  }
  if (!checkpoints.empty()) {
    result["evaluation_load"] = measure_under_evaluation(
        binary, {"--recordings", (recordings / "load").string(), "--stream-size", "256x256", "--autorun", "expert",
                 "--scene", scene},
        checkpoints, seconds);
  }
  std::filesystem::remove_all(recordings);
  const std::string text = result.dump(2);
  std::printf("%s\n", text.c_str());
  if (args.has("out")) std::ofstream(args.text("out")) << text << "\n";
  return 0;
}

}  // namespace tra::station
