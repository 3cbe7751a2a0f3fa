// The scene and expert commands: scenes, tasks, render, demos, expert-eval, showcase.

#include "cli/commands.h"

#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <map>
#include <numeric>
#include <optional>
#include <sstream>

#include <nlohmann/json.hpp>

#include "base/args.h"
#include "cli/demos.h"
#include "sim/base/error.h"
#include "sim/episodes/episode.h"
#include "sim/episodes/episode_file.h"
#include "sim/physics/world.h"
#include "sim/render/renderer.h"
#include "sim/render/video.h"
#include "sim/scene/scene.h"
#include "sim/tasks/expert.h"
#include "sim/tasks/task.h"
#include "store/expert_recording.h"
#include "store/index.h"

namespace tra::station {
namespace {

using Clock = std::chrono::steady_clock;
namespace fs = std::filesystem;

double seconds_since(Clock::time_point start) {
  return std::chrono::duration<double>(Clock::now() - start).count();
}

sim::RendererOptions renderer_options(const Args& args) {
  sim::RendererOptions options;
  try {
    options.egl_platform = sim::parse_egl_platform(args.text("egl", "auto"));
  } catch (const sim::RenderError& e) {
    throw std::invalid_argument(std::string("--egl: ") + e.what());
  }
  return options;
}

// the tasks selected by --scene / --task (all scenes' tasks when neither is given)
// --cameras a,b: names of the scene's cameras, each once
std::vector<std::string> camera_list(const std::string& text, const sim::World& world) {
  std::vector<std::string> cameras;
  std::stringstream in(text);
  for (std::string name; std::getline(in, name, ',');) {
    if (name.empty()) continue;
    if (mj_name2id(world.model(), mjOBJ_CAMERA, name.c_str()) < 0) {
      std::string known;
      for (int i = 0; i < world.model()->ncam; ++i) {
        known += (known.empty() ? "" : ", ") + std::string(mj_id2name(world.model(), mjOBJ_CAMERA, i));
      }
      throw std::invalid_argument("--cameras: scene '" + world.scene().name + "' has no camera '" +
                                  name + "' (it has " + known + ")");
    }
    if (std::find(cameras.begin(), cameras.end(), name) != cameras.end()) {
      throw std::invalid_argument("--cameras: '" + name + "' is listed twice");
    }
    cameras.push_back(name);
  }
  if (cameras.empty()) throw std::invalid_argument("--cameras: no camera named (use --no-frames for none)");
  return cameras;
}

std::vector<sim::Task> selected_tasks(const Args& args) {
  std::vector<std::string> scenes;
  if (args.has("scene")) {
    scenes.push_back(args.text("scene"));
  } else {
    for (const auto& name : sim::list_scenes()) {
      if (sim::scene_has_tasks(name)) scenes.push_back(name);
    }
  }
  std::vector<sim::Task> tasks;
  for (const auto& name : scenes) {
    const sim::Scene scene = sim::load_scene(name);
    if (args.has("task")) {
      tasks.push_back(sim::find_task(scene, args.text("task")));
    } else {
      for (auto& t : sim::load_tasks(scene)) tasks.push_back(std::move(t));
    }
  }
  return tasks;
}

// an unrecorded expert episode that runs the whole plan, as the success table counts them
// With `trace`, prints each step's expert phase and what the task still lacks.
sim::EpisodeResult expert_episode(sim::World& world, const sim::Task& task, std::uint64_t seed,
                                  bool trace = false) {
  sim::ScriptedExpert expert(task.expert);
  sim::EpisodeOptions options;
  options.stop_on_success = false;
  options.record = false;
  if (trace) {
    options.on_step = [&](const sim::World& w, const sim::Action&, const sim::TaskProgress& p) {
      std::string lacking;
      for (const auto& g : p.sub_goals) {
        if (!g.met) lacking += (lacking.empty() ? "" : "; ") + (g.why_not.empty() ? g.description : g.why_not);
      }
      std::printf("  seed %llu step %3d  %-40s %s\n", static_cast<unsigned long long>(seed),
                  w.step_index(), expert.phase().c_str(),
                  p.success ? "success" : lacking.c_str());
    };
  }
  sim::EpisodeResult result = sim::run_episode(world, task, expert, seed, options);
  if (trace && result.error) {
    std::printf("  seed %llu stopped: %s\n", static_cast<unsigned long long>(seed), result.error->c_str());
  }
  return result;
}

}  // namespace

int run_scenes(int argc, char** argv) {
  Args args(argc, argv, 2, {});
  for (const auto& name : sim::list_scenes()) {
    const sim::Scene scene = sim::load_scene(name);
    std::printf("%-26s %s\n", scene.name.c_str(), scene.description.c_str());
    std::string objects;
    for (const auto& o : scene.objects) objects += (objects.empty() ? "" : ", ") + o.name;
    std::printf("%-26s objects: %s\n", "", objects.empty() ? "(none)" : objects.c_str());
  }
  return 0;
}

int run_tasks(int argc, char** argv) {
  Args args(argc, argv, 2, {"scene", "task"});
  for (const auto& t : selected_tasks(args)) {
    std::printf("%-24s %-30s %-26s %3d steps  \"%s\"\n    success: %s\n", t.scene.c_str(),
                t.id.c_str(), t.set.c_str(), t.step_limit, t.instruction.c_str(),
                t.success.describe().c_str());
  }
  return 0;
}

int run_render(int argc, char** argv) {
  Args args(argc, argv, 2, {"scene", "camera", "size", "seed", "out", "task", "egl"});
  const sim::Scene scene = sim::load_scene(args.text("scene"));
  const auto [width, height] = args.size("size", {256, 256});
  const auto seed = static_cast<std::uint64_t>(args.integer("seed", 0));
  const std::string out = args.text("out");
  sim::World world(scene);
  sim::StartConditions start;
  if (args.has("task")) start = sim::find_task(scene, args.text("task")).start;
  world.reset(seed, start);
  sim::Renderer renderer(world.model(), renderer_options(args));
  const sim::Image image =
      renderer.render(world.data(), args.text("camera", "over_shoulder"), width, height);
  sim::write_png(image, out);
  std::printf("%s (%dx%d, %s)\n", out.c_str(), width, height, renderer.description().c_str());
  return 0;
}

int run_demos(int argc, char** argv) {
  Args args(argc, argv, 2,
            {"scene", "task", "tasks", "episodes", "episodes-per-task", "out", "seed-start", "size",
             "egl", "workers", "noise", "cameras", "seed-stride", "arm-starts", "physics"},
            {"no-frames", "staged-starts", "staged-by-expert", "random-placement", "resume",
             "allow-compositional"});
  if (args.has("episodes") && args.has("episodes-per-task")) {
    throw std::invalid_argument("--episodes and --episodes-per-task are one setting: give one");
  }
  DemoPlan plan;
  plan.episodes_per_task = static_cast<int>(args.integer(
      args.has("episodes-per-task") ? "episodes-per-task" : "episodes", 10, 1, 1000000));
  plan.first_seed = static_cast<std::uint64_t>(args.integer("seed-start", 0));
  plan.seed_stride = static_cast<std::uint64_t>(args.integer("seed-stride", 0, 0));
  plan.workers = static_cast<int>(args.integer("workers", 1, 1, 256));
  plan.physics = sim::parse_physics(args.text("physics", "mujoco"));
  plan.recording.kind = "demo";
  if (args.has("noise")) plan.recording.translation_noise_m = parse_noise_flag(args.text("noise"));
  plan.recording.staged_start = args.on("staged-starts");
  plan.recording.staged_by_expert = args.on("staged-by-expert");
  plan.recording.random_placement = args.on("random-placement");
  plan.resume = args.on("resume");
  if (args.has("arm-starts")) {
    plan.recording.arm_start_probability =
        parse_real_flag("arm-starts", args.text("arm-starts"), 0.0, 1.0, "a probability in [0, 1]");
  }
  if (args.on("no-frames")) {
    for (const std::string flag : {"size", "egl", "cameras"}) {
      if (args.has(flag)) {
        throw std::invalid_argument("--" + flag + " sets how frames are rendered; --no-frames " +
                                    "records none");
      }
    }
    plan.recording.cameras.clear();
  } else {
    std::tie(plan.recording.frame_width, plan.recording.frame_height) =
        args.size("size", {128, 128});
    plan.renderer = renderer_options(args);

  }
  const std::string out = args.text("out");
  const sim::Scene scene = sim::load_scene(args.text("scene"));
  auto flag = [&](const std::string& name) {
    return args.has(name) ? std::optional<std::string>(args.text(name)) : std::nullopt;
  };
  plan.tasks = select_demo_tasks(scene, flag("task"), flag("tasks"), args.on("allow-compositional"));
  if (args.has("cameras")) plan.recording.cameras = camera_list(args.text("cameras"), sim::World(scene));

  EpisodeIndex index(out);
  const int total = static_cast<int>(plan.tasks.size()) * plan.episodes_per_task;
  DemoProgress progress(stderr, total, ::isatty(::fileno(stderr)) == 1);
  progress.update(0, 0);
  const DemoCounts counts = record_demos(
      scene, plan, index,
      [&](const sim::EpisodeSummary& e, const fs::path& file, const DemoCounts& so_far) {
        // the bar shares the terminal with these lines: wipe it, print, draw it again
        progress.clear();
        std::printf("%s  steps %3d  success %d  partial %.2f%s\n", file.string().c_str(), e.steps,
                    e.progress.success, e.progress.partial,
                    e.error ? ("  error: " + *e.error).c_str() : "");
        std::fflush(stdout);
        progress.update(so_far.episodes, so_far.successes, so_far.resumed);
      });
  progress.finish();
  if (counts.tasks.size() > 1) {
    std::size_t width = 0;
    for (const auto& t : counts.tasks) width = std::max(width, t.id.size());
    for (const auto& t : counts.tasks) {
      std::printf("  %-*s %d/%d successful\n", static_cast<int>(width), t.id.c_str(), t.successes,
                  t.episodes);
    }
  }
  std::printf("%d/%d successful\n", counts.successes, counts.episodes);
  for (const std::string& why : counts.diverged) {
    std::fprintf(stderr, "skipped, the simulation diverged: %s\n", why.c_str());
  }
  return 0;
}

std::string failure_reason(const sim::EpisodeResult& e) {
  // a diverged episode stopped early: its unmet sub-goals say only where it stopped
  if (e.error) return "simulation error";
  for (const auto& g : e.progress.sub_goals) {
    if (g.met) continue;
    if (g.why_not.empty()) return g.description + ": not met";
    // "banana is not over plate (17.1 cm from its middle, ...)": the measurements make every
    // episode's text its own, so a table counts the reason without them
    return g.why_not.substr(0, g.why_not.find(" ("));
  }
  return "not settled long enough";
}

int run_expert_eval(int argc, char** argv) {
  Args args(argc, argv, 2, {"scene", "task", "seeds", "seed-start", "json", "physics"}, {"trace"});
  sim::WorldOptions world_options;
  world_options.physics = sim::parse_physics(args.text("physics", "mujoco"));
  const long long seeds = args.integer("seeds", 50, 1, 100000);
  const bool trace = args.on("trace");
  const long long first_seed = args.integer("seed-start", 0);
  nlohmann::json table = nlohmann::json::array();
  std::printf("%-24s %-34s %-26s %8s %8s %6s %7s\n", "scene", "task", "set", "success",
              "partial", "steps", "ep/s");
  std::unique_ptr<sim::World> world;
  for (const auto& task : selected_tasks(args)) {
    if (!world || world->scene().name != task.scene) {
      world = std::make_unique<sim::World>(sim::load_scene(task.scene), world_options);
    }
    int successes = 0;
    double partial = 0, steps = 0;
    std::vector<std::uint64_t> failed;
    std::map<std::string, int> failure_reasons;  // why the first unmet sub-goal was not met
    const auto start = Clock::now();
    for (long long i = 0; i < seeds; ++i) {
      const auto seed = static_cast<std::uint64_t>(first_seed + i);
      const sim::EpisodeResult e = expert_episode(*world, task, seed, trace);
      successes += e.progress.success ? 1 : 0;
      if (!e.progress.success) {
        failed.push_back(seed);
        ++failure_reasons[failure_reason(e)];
      }
      partial += e.progress.partial;
      steps += e.steps;
    }
    const double elapsed = seconds_since(start);
    const double rate = static_cast<double>(successes) / static_cast<double>(seeds);
    std::printf("%-24s %-34s %-26s %7.0f%% %8.2f %6.1f %7.2f\n", task.scene.c_str(),
                task.id.c_str(), task.set.c_str(), 100 * rate, partial / seeds, steps / seeds,
                seeds / elapsed);
    for (const auto& [reason, count] : failure_reasons) {
      std::printf("    %d failed: %s\n", count, reason.c_str());
    }
    std::fflush(stdout);
    table.push_back({{"scene", task.scene}, {"task", task.id}, {"set", task.set},
                     {"physics", sim::to_string(world_options.physics)},
                     {"compositional", task.compositional}, {"seeds", seeds},
                     {"success_rate", rate}, {"mean_partial", partial / seeds},
                     {"mean_steps", steps / seeds}, {"failed_seeds", failed},
                     {"failure_reasons", failure_reasons},
                     {"episodes_per_s", seeds / elapsed}});
  }
  if (args.has("json")) {
    std::ofstream(args.text("json")) << table.dump(1) << "\n";
  }
  return 0;
}

int run_showcase(int argc, char** argv) {
  Args args(argc, argv, 2, {"out", "scene", "task", "seed", "size", "egl", "physics"});
  const sim::Scene scene = sim::load_scene(args.text("scene", "drawer"));
  const sim::Task task = sim::find_task(scene, args.text("task", "put_mushroom_in_drawer"));
  const auto seed = static_cast<std::uint64_t>(args.integer("seed", 0));
  const auto [width, height] = args.size("size", {640, 480});
  EpisodeIndex index(args.text("out", "recordings"));

  sim::WorldOptions world_options;
  world_options.physics = sim::parse_physics(args.text("physics", "mujoco"));
  sim::World world(scene, world_options);
  sim::Renderer renderer(world.model(), renderer_options(args));
  std::vector<sim::Image> frames;
  std::vector<std::string> captions;
  ExpertRecordingOptions recording;
  recording.on_state = [&](const sim::World& w, const sim::TaskProgress& p) {
    frames.push_back(renderer.render(w.data(), "over_shoulder", width, height));
    captions.push_back("step " + std::to_string(w.step_index()) + (p.success ? "  success" : ""));
  };
  const sim::EpisodeRecord record = record_expert_episode(world, &renderer, task, seed, recording);
  const sim::EpisodeSummary& e = record.summary;

  sim::VideoWriter video(index.video_path(e.id), e.control_hz, width, height);
  for (const auto& frame : frames) video.write(frame);
  video.close();
  const fs::path sheet = index.dir() / (e.id + "-sheet.png");
  sim::write_png(sim::episode_sheet(frames, captions), sheet.string());
  const fs::path episode = index.episode_path(e.id);
  sim::write_episode_file(record, episode);
  index.add(e);

  std::printf("task     %s: \"%s\"\n", task.id.c_str(), task.instruction.c_str());
  std::printf("result   %s after %d steps (partial %.2f)\n",
              e.progress.success ? "success" : "failure", e.steps, e.progress.partial);
  std::printf("video    %s (%s, %d frames)\n", video.path().c_str(), video.codec().c_str(),
              video.frames());
  std::printf("sheet    %s\n", sheet.c_str());
  std::printf("episode  %s\n", episode.c_str());
  return 0;
}

}  // namespace tra::station
