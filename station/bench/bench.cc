// `station bench`: throughput of the simulation, the renderer and the expert, as JSON. Costs
// that are compared are measured interleaved in one run, so machine noise hits both alike.
// `station bench --policy`: the trainer against Debian's python3-torch and the policy's latency
// per control step instead (bench_policy.h); `station bench --eval`: evaluation episodes per
// hour (bench_eval.h).

#include "bench/bench.h"

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <fstream>
#include <iterator>
#include <memory>
#include <set>
#include <stdexcept>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "base/args.h"
#include "bench/bench_eval.h"
#include "bench/bench_policy.h"
#include "sim/episodes/episode.h"
#include "sim/physics/world.h"
#include "sim/render/renderer.h"
#include "sim/tasks/expert.h"

namespace tra::station {
namespace {

using Clock = std::chrono::steady_clock;

double median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  return v[v.size() / 2];
}

template <typename F>
double time_s(F&& f) {
  const auto start = Clock::now();
  f();
  return std::chrono::duration<double>(Clock::now() - start).count();
}

// World::step against the same number of raw mj_step calls on the same model, from the same
// state and driving the servos to the same final targets, so that both simulate the same
// motion and the difference is the controller's own cost (IK, ramp, gravity compensation)
nlohmann::ordered_json bench_step_overhead(const std::string& scene_name, int rounds) {
  sim::World world(sim::load_scene(scene_name));
  world.reset(0);
  const mjModel* m = world.model();
  sim::DataPtr before(mj_makeData(m));
  sim::DataPtr raw(mj_makeData(m));
  const int substeps = world.substeps_per_control();
  std::vector<double> world_s, raw_s;
  for (int r = 0; r < rounds; ++r) {
    if (r % 10 == 0) world.reset(static_cast<std::uint64_t>(r));
    mj_copyData(before.get(), m, world.data());
    const double sign = (r % 2 == 0) ? 1.0 : -1.0;
    world_s.push_back(time_s([&] { world.step({0.01 * sign, 0.01 * sign, 0, 0, 0, 0.05, 1}); }));
    mj_copyData(raw.get(), m, before.get());
    mju_copy(raw->ctrl, world.data()->ctrl, m->nu);
    raw_s.push_back(time_s([&] {
      for (int k = 0; k < substeps; ++k) mj_step(m, raw.get());
    }));
  }
  const double w = median(world_s), r = median(raw_s);
  return {{"scene", scene_name},
          {"world_step_ms", 1e3 * w},
          {"raw_mj_step_x" + std::to_string(substeps) + "_ms", 1e3 * r},
          {"overhead", w / r - 1.0},
          {"physics_steps_per_s", substeps / r},
          {"real_time_factor", 1.0 / (w * world.options().control_hz)}};
}

nlohmann::ordered_json bench_render(int frames) {
  sim::World world(sim::load_scene("drawer"));
  sim::Renderer renderer(world.model());
  nlohmann::ordered_json out = {{"egl", renderer.description()}};
  sim::Image image;
  for (const auto& [w, h] : std::vector<std::pair<int, int>>{{128, 128}, {256, 256}, {640, 480}}) {
    renderer.render_into(world.data(), "over_shoulder", w, h, image);  // warm up
    const double s = time_s([&] {
      for (int i = 0; i < frames; ++i) renderer.render_into(world.data(), "over_shoulder", w, h, image);
    });
    out[std::to_string(w) + "x" + std::to_string(h) + "_fps"] = frames / s;
  }
  return out;
}

nlohmann::ordered_json bench_expert(const std::string& scene_name, const std::string& task_id, int episodes) {
  const sim::Scene scene = sim::load_scene(scene_name);
  const sim::Task task = sim::find_task(scene, task_id);
  sim::World world(scene);
  int steps = 0, successes = 0;
  const double s = time_s([&] {
    for (int i = 0; i < episodes; ++i) {
      const auto e = sim::run_expert_episode(world, task, static_cast<std::uint64_t>(i));
      steps += e.steps;
      successes += e.progress.success ? 1 : 0;
    }
  });
  return {{"scene", scene_name},       {"task", task_id},
          {"episodes", episodes},      {"successes", successes},
          {"episodes_per_s", episodes / s}, {"control_steps_per_s", steps / s}};
}

// The scripted expert's control steps per second under each physics engine: the same task and
// seeds, the engines' episodes alternating so that both see the same machine load. The time
// includes each episode's reset, which MuJoCo settles under both engines.
nlohmann::ordered_json bench_physics(const std::string& scene_name, const std::string& task_id, int episodes) {
  const sim::Scene scene = sim::load_scene(scene_name);
  const sim::Task task = sim::find_task(scene, task_id);
  struct Engine {
    sim::Physics physics;
    std::unique_ptr<sim::World> world;
    int steps = 0, successes = 0;
    double seconds = 0;
  };
  std::vector<Engine> engines;
  for (const sim::Physics physics : {sim::Physics::kMuJoCo, sim::Physics::kBullet}) {
    sim::WorldOptions options;
    options.physics = physics;
    engines.push_back({physics, std::make_unique<sim::World>(scene, options)});
  }
  for (int i = 0; i < episodes; ++i) {
    for (Engine& engine : engines) {
      engine.seconds += time_s([&] {
        const auto e = sim::run_expert_episode(*engine.world, task, static_cast<std::uint64_t>(i), /*record=*/false);
        engine.steps += e.steps;
        engine.successes += e.progress.success ? 1 : 0;
      });
    }
  }
  nlohmann::ordered_json out = {{"scene", scene_name}, {"task", task_id}, {"episodes", episodes}};
  for (const Engine& engine : engines) {
    out[sim::to_string(engine.physics)] = {{"successes", engine.successes},
                                          {"control_steps_per_s", engine.steps / engine.seconds},
                                          {"physics_steps_per_s", engine.steps * engine.world->substeps_per_control() /
                                                                      engine.seconds}};
  }
  out["bullet_time_per_step_over_mujoco"] =
      (engines[1].seconds / engines[1].steps) / (engines[0].seconds / engines[0].steps);
  return out;
}

// the simulation, renderer and expert throughput of every scene
void run_sim_bench(nlohmann::ordered_json& report, bool quick) {
  for (const char* scene : {"empty", "drawer", "semantic_generalization", "dependency",
                            "task_generalization"}) {
    report["step_overhead"].push_back(bench_step_overhead(scene, quick ? 10 : 60));
  }
  report["render"] = bench_render(quick ? 10 : 100);
  const std::vector<std::pair<const char*, const char*>> experts = {
      {"drawer", "open_drawer"},
      {"semantic_generalization", "put_corn_in_bowl"},
      {"dependency", "corn_plate_then_sushi_pot"},
      {"task_generalization", "sweep_towel_a_right"}};
  for (const auto& [scene, task] : experts) {
    report["expert"].push_back(bench_expert(scene, task, quick ? 1 : 5));
  }
  for (const auto& [scene, task] : experts) report["physics"].push_back(bench_physics(scene, task, quick ? 1 : 5));
}

// --policy: the trainer against python3-torch and the policy's latency (bench_policy.h)
nlohmann::ordered_json policy_report(const Args& args, bool quick) {
  PolicyBenchOptions o;
  o.rounds = static_cast<int>(args.integer("rounds", quick ? 2 : 3, 1, 100));
  o.steps = static_cast<int>(args.integer("steps", quick ? 8 : 30, 1, 100000));
  o.warmup_steps = std::clamp(o.steps / 4, 1, 3);
  o.inference_steps =
      static_cast<int>(args.integer("inference-steps", quick ? 30 : 200, 1, 100000));
  o.batch = static_cast<int>(args.integer("batch", 128, 2, 65536));
  o.threads = static_cast<int>(args.integer("threads", 2, 1, 256));
  o.image_size = static_cast<int>(args.integer("image-size", o.image_size, 16, 1024));
  o.reference = args.text("reference", default_policy_reference().string());
  o.python = args.text("python", o.python.string());
  return bench_policy(o);
}

constexpr const char* kPolicyFlags[] = {"reference", "python",  "steps",           "rounds",
                                        "batch",     "threads", "inference-steps", "image-size"};

}  // namespace

int run_bench(int argc, char** argv) {
  std::set<std::string> flags = {"out", "seeds", "workers"};
  flags.insert(std::begin(kPolicyFlags), std::end(kPolicyFlags));
  Args args(argc, argv, 2, flags, {"quick", "policy", "eval"});
  const bool quick = args.on("quick");
  if (args.on("policy") && args.on("eval")) throw std::invalid_argument("--policy and --eval: one benchmark at a time");
  for (const char* flag : {"seeds", "workers"}) {
    if (args.has(flag) && !args.on("eval")) throw std::invalid_argument(std::string("--") + flag + ": only with --eval");
  }
  nlohmann::ordered_json report;
  if (args.on("policy")) {
    report = policy_report(args, quick);
  } else if (args.on("eval")) {
    EvalBenchOptions o;
    o.station = std::filesystem::read_symlink("/proc/self/exe");
    o.seeds = static_cast<int>(args.integer("seeds", quick ? 2 : 10, 1, 10000));
    o.workers = static_cast<int>(args.integer("workers", 2, 1, 64));
    report = bench_eval(o);
  } else {
    for (const char* flag : kPolicyFlags) {
      if (args.has(flag))
        throw std::invalid_argument(std::string("--") + flag + ": only with --policy");
    }
    run_sim_bench(report, quick);
  }
  const std::string text = report.dump(2);
  std::printf("%s\n", text.c_str());
  if (args.has("out")) std::ofstream(args.text("out")) << text << "\n";
  return 0;
}

}  // namespace tra::station
