#include "bench/bench_eval.h"

#include <chrono>
#include <fstream>
#include <stdexcept>
#include <string>
#include <vector>

#include "base/station_process.h"
#include "eval/runner.h"

namespace tra::station {
namespace {

namespace fs = std::filesystem;
using Clock = std::chrono::steady_clock;

struct SceneUnderTest {
  const char* kind;  // "rigid" or "cloth"
  const char* scene;
  std::vector<const char*> tasks;
};

const std::vector<SceneUnderTest> kScenes = {
    {"rigid", "drawer", {"open_drawer", "put_mushroom_in_drawer", "close_drawer"}},
    {"cloth", "task_generalization", {"sweep_towel_a_right", "fold_cloth_corner_0_0"}},
};

std::string run_or_throw(const std::string& command) {
  const auto [status, output] = run_command(command);
  if (status != 0) {
    throw std::runtime_error("bench --eval: `" + command + "` failed (" + std::to_string(status) +
                             "):\n" + output);
  }
  return output;
}

std::string joined(const std::vector<const char*>& tasks, const std::string& prefix = "") {
  std::string out;
  for (const char* t : tasks) out += (out.empty() ? "" : ",") + prefix + t;
  return out;
}

// a checkpoint that has barely learnt: its episodes mostly run to the step limit
fs::path tiny_checkpoint(const fs::path& station, const fs::path& dir, const SceneUnderTest& s,
                         const std::string& mode) {
  const fs::path demos = dir / (std::string(s.scene) + "-" + mode + "-demos");
  const fs::path checkpoint = dir / (std::string(s.scene) + "-" + mode + ".pt");
  run_or_throw(station.string() + " demos --scene " + s.scene + " --tasks " + joined(s.tasks) +
               " --episodes-per-task 2 --workers 2 " +
               (mode == "state" ? "--no-frames" : "--cameras over_shoulder") + " --out " +
               demos.string());
  run_or_throw(station.string() + " train --method tra --mode " + mode + " --data " +
               demos.string() + " --steps 20 --batch 16 --warmup 0 --log-every 20 --threads 2" +
               " --out " + checkpoint.string());
  return checkpoint;
}

nlohmann::ordered_json time_eval(const EvalBenchOptions& o, const fs::path& dir,
                                 const SceneUnderTest& s, const std::string& mode,
                                 const fs::path& checkpoint, const std::string& video) {
  const fs::path out = dir / (std::string(s.scene) + "-" + mode + "-" + video);
  const std::string command =
      o.station.string() + " eval --suite " + joined(s.tasks, std::string(s.scene) + ":") +
      " --seeds 1000-" + std::to_string(1000 + o.seeds - 1) + " --conditioning language" +
      " --workers " + std::to_string(o.workers) + " --video " + video + " --policy " +
      checkpoint.string() + " --out " + out.string();
  const auto started = Clock::now();
  run_or_throw(command);
  const double wall_s = std::chrono::duration<double>(Clock::now() - started).count();
  int episodes = 0, successes = 0;
  long long steps = 0;
  for (const auto& [index, row] : eval::read_rows(eval::RunFolder{out})) {
    ++episodes;
    successes += row.success ? 1 : 0;
    steps += row.steps;
  }
  const double per_hour = episodes / wall_s * 3600.0;
  nlohmann::ordered_json result = {{"kind", s.kind},
                                   {"scene", s.scene},
                                   {"mode", mode},
                                   {"video", video},
                                   {"episodes", episodes},
                                   {"successes", successes},
                                   {"mean_steps", episodes > 0 ? double(steps) / episodes : 0.0},
                                   {"wall_s", wall_s},
                                   {"episodes_per_hour", per_hour},
                                   {"control_steps_per_s", steps / wall_s}};
  if (std::string(s.kind) == "rigid" && mode == "state" && video == "none") {
    result["target_episodes_per_hour"] = 1000;
    result["meets_target"] = per_hour >= 1000;
  }
  return result;
}

}  // namespace

nlohmann::ordered_json bench_eval(const EvalBenchOptions& o) {
  if (o.seeds < 1 || o.workers < 1) throw std::invalid_argument("bench --eval: seeds and workers must be at least 1");
  const fs::path dir = fresh_dir("bench-eval");
  nlohmann::ordered_json report = {{"workers", o.workers}, {"seeds_per_task", o.seeds},
                                   {"conditioning", "language"}, {"runs", nlohmann::json::array()}};
  try {
    for (const SceneUnderTest& s : kScenes) {
      for (const std::string mode : {"state", "pixels"}) {
        const fs::path checkpoint = tiny_checkpoint(o.station, dir, s, mode);
        // a pixels policy renders its frames whatever the video; state runs show each video's cost
        const std::vector<std::string> videos =
            mode == "state" ? std::vector<std::string>{"none", "policy", "hq"}
                            : std::vector<std::string>{"policy"};
        for (const std::string& video : videos) {
          report["runs"].push_back(time_eval(o, dir, s, mode, checkpoint, video));
        }
      }
    }
  } catch (...) {
    fs::remove_all(dir);
    throw;
  }
  fs::remove_all(dir);
  return report;
}

}  // namespace tra::station
