#include <algorithm>
#include <cmath>
#include <cstdio>
#include <deque>
#include <filesystem>
#include <fstream>
#include <map>
#include <memory>
#include <optional>
#include <set>
#include <sstream>

#include <unistd.h>

#include "base/args.h"
#include "base/clock.h"
#include "base/inference_flags.h"
#include "base/task_list.h"
#include "cli/commands.h"
#include "policy/checkpoint.h"
#include "policy/config.h"
#include "policy/dataset.h"
#include "policy/policy.h"
#include "policy/trainer.h"
#include "policy/vocabulary.h"
#include "sim/episodes/episode.h"
#include "sim/render/renderer.h"
#include "sim/render/video.h"
#include "sim/tasks/expert.h"
#include "sim/tasks/task.h"

namespace tra::station {
namespace {

namespace fs = std::filesystem;

double real_flag(const Args& args, const std::string& flag, double fallback, double lo, double hi) {
  if (!args.has(flag)) return fallback;
  std::ostringstream range;
  range << "a number in [" << lo << ", " << hi << "]";
  return parse_real_flag(flag, args.text(flag), lo, hi, range.str());
}

// A logged loss or accuracy, or a dash for a term the method lacks (NaN in TrainStatus)
std::string term(double value, int decimals) {
  if (std::isnan(value)) return "-";
  char text[32];
  std::snprintf(text, sizeof text, "%.*f", decimals, value);
  return text;
}

}  // namespace

int run_train(int argc, char** argv) {
  Args args(argc, argv, 2,
            {"method", "mode", "data", "scene", "tasks", "steps", "out", "metrics", "batch",
             "lr", "lr-schedule", "warmup", "alpha", "alpha-task", "gamma", "latent", "hidden", "seed",
             "threads", "per-episode", "checkpoint-every", "log-every", "holdout", "image-size",
             "weight-decay", "state-noise", "holdout-seed", "stitch"},
            {"resume", "include-failed", "head-features", "film", "head-remaining",
             "allow-compositional"});
  policy::TrainConfig config;
  config.method = policy::parse_method(args.text("method", "tra"));
  config.mode = policy::parse_observation_mode(args.text("mode", "state"));
  config.image_size = static_cast<int>(args.integer("image-size", config.image_size, 16, 1024));
  config.steps = args.integer("steps", config.steps, 0);
  config.batch = static_cast<int>(args.integer("batch", config.batch, 2, 1 << 16));
  config.learning_rate = real_flag(args, "lr", config.learning_rate, 1e-8, 1.0);
  config.lr_schedule = args.text("lr-schedule", config.lr_schedule);
  config.warmup_steps = static_cast<int>(args.integer("warmup", config.warmup_steps, 0, 1 << 30));
  config.alpha = real_flag(args, "alpha", config.alpha, 0.0, 1e6);
  config.alpha_task = real_flag(args, "alpha-task", config.alpha_task, 0.0, 1e6);
  config.gamma = real_flag(args, "gamma", config.gamma, 0.0, 0.9999);
  config.latent = static_cast<int>(args.integer("latent", config.latent, 1, 4096));
  config.hidden = static_cast<int>(args.integer("hidden", config.hidden, 1, 8192));
  config.weight_decay = real_flag(args, "weight-decay", config.weight_decay, 0.0, 10.0);
  config.state_noise = real_flag(args, "state-noise", config.state_noise, 0.0, 10.0);
  config.stitch = real_flag(args, "stitch", config.stitch, 0.0, 1.0);
  config.head_features = args.on("head-features");
  config.film = args.on("film");
  config.head_remaining = args.on("head-remaining");
  config.seed = static_cast<std::uint64_t>(args.integer("seed", 0));
  config.threads = static_cast<int>(args.integer("threads", config.threads, 1, 256));
  config.per_episode = static_cast<int>(args.integer("per-episode", config.per_episode, 1, 1 << 16));
  config.checkpoint_every =
      static_cast<int>(args.integer("checkpoint-every", config.checkpoint_every, 1, 1 << 30));
  config.log_every = static_cast<int>(args.integer("log-every", config.log_every, 1, 1 << 30));
  const double holdout = real_flag(args, "holdout", 0.0, 0.0, 0.9);
  // the split's own seed, so that runs of several training seeds can hold out the same episodes
  const auto holdout_seed =
      static_cast<std::uint64_t>(args.integer("holdout-seed", static_cast<long long>(config.seed)));
  const fs::path out = args.text("out");

  policy::DatasetFilter filter;
  filter.scene = args.text("scene", "");
  if (args.has("tasks")) {
    filter.tasks = filter.scene.empty()
                       ? parse_task_ids("tasks", args.text("tasks"))
                       : task_ids(parse_task_list("tasks", args.text("tasks"),
                                                  sim::load_scene(filter.scene),
                                                  filter.include_compositional
                                                      ? TaskKinds::kAny
                                                      : TaskKinds::kSingleStep));
  }
  filter.include_failed = args.on("include-failed");
  filter.include_compositional = args.on("allow-compositional");
  std::vector<fs::path> sources;  // --data a,b: several folders or dataset files as one set
  for (const auto& source : split_list(args.text("data", "recordings"))) sources.push_back(source);
  const policy::Dataset all = policy::Dataset::load(sources, filter, {config.mode, config.image_size});
  const policy::DatasetReport& report = all.report();
  std::fprintf(stderr,
               "data     %d episodes, %lld steps of scene '%s', %zu tasks (skipped: %d failed, %d "
               "compositional, %d filtered out, %zu unreadable)\n",
               report.episodes, all.steps(), all.scene().c_str(), all.tasks().size(), report.failed,
               report.compositional, report.filtered_out, report.unreadable.size());
  for (const auto& why : report.unreadable) std::fprintf(stderr, "  unreadable: %s\n", why.c_str());
  if (report.compositional_taken > 0) {
    std::fprintf(stderr,
                 "ceiling  %d demonstrations of compositional tasks are in the training set "
                 "(--allow-compositional): an evaluation of those tasks holds nothing out\n",
                 report.compositional_taken);
  }
  policy::Dataset train_data = all;
  std::optional<policy::Dataset> held_out;
  if (holdout > 0) {
    auto [kept, held] = all.split(holdout, holdout_seed);
    train_data = std::move(kept);
    held_out = std::move(held);
    std::fprintf(stderr, "split    %zu episodes to train on, %zu held out\n",
                 train_data.episodes().size(), held_out->episodes().size());
  }

  if (config.stitch > 0) {
    const std::vector<policy::StitchJoin>& joins = train_data.stitch();
    std::set<int> pairs;
    for (const auto& j : joins) pairs.insert(j.task);
    std::fprintf(stderr,
                 "stitch   %zu pairs of demonstrations where one ends as the other starts, of %zu "
                 "pairs of tasks: %.0f%% of each batch's rows\n",
                 joins.size(), pairs.size(), 100 * config.stitch);
    if (joins.empty()) {
      throw std::invalid_argument(
          "--stitch: no demonstration starts where another ends (record them with "
          "`station demos --staged-starts`)");
    }
  }
  // what the temporal term can learn from these pairs (issue 33): a positive at the last state
  // says only which task it is, and single-step demonstrations hold no pair across two stages
  const std::string spanning =
      config.stitch > 0 ? "the stitched rows' pairs span two stages, the others lie within one"
                        : "every pair lies within one single-step demonstration: none spans two "
                          "stages";
  std::fprintf(stderr,
               "pairs    %.0f%% of the temporal positives are their episode's last state (gamma "
               "%g); %s\n",
               100 * policy::expected_share_of_positives_at_last_state(train_data, config.gamma),
               config.gamma, spanning.c_str());
  // and whether a chained clause will start where its demonstrations did
  if (const policy::StageGap gap = policy::stage_gap(train_data); gap.tasks > 1) {
    std::fprintf(stderr,
                 "stages   a demonstration ends %.3f m (the arm) from where the other tasks' start, "
                 "whose starts lie within %.3f m of their mean: a clause chained after another "
                 "begins %s\n",
                 gap.arm_end_to_next_start_m, gap.arm_start_spread_m,
                 gap.arm_end_to_next_start_m > 2 * gap.arm_start_spread_m + 0.02
                     ? "where none of its demonstrations did"
                     : "about where its demonstrations did");
  }

  policy::TrainOptions options;
  options.checkpoint = out;
  options.resume = args.on("resume");
  options.metrics = args.has("metrics") ? fs::path(args.text("metrics"))
                                        : fs::path(out).replace_extension(".metrics.jsonl");
  const bool terminal = ::isatty(STDERR_FILENO) != 0;
  options.on_log = [&](const policy::TrainStatus& s) {
    const double rate = s.samples_per_s / config.batch;
    const double eta = rate > 0 ? static_cast<double>(s.steps - s.step) / rate : 0.0;
    char line[512];
    std::snprintf(
        line, sizeof line,
        "step %lld/%lld  loss %.4f  bc %s/%s  nce %s/%s  acc %s/%s  %.0f samples/s  ETA %s", s.step,
        s.steps, s.loss, term(s.bc_language, 4).c_str(), term(s.bc_goal, 4).c_str(),
        term(s.nce_temporal, 3).c_str(), term(s.nce_task, 3).c_str(),
        term(s.accuracy_temporal, 2).c_str(), term(s.accuracy_task, 2).c_str(), s.samples_per_s,
        format_duration(eta).c_str());
    std::fprintf(stderr, terminal ? "\r%s\033[K" : "%s\n", line);
    std::fflush(stderr);
  };
  std::fprintf(stderr, "train    %s (%s mode) for %lld steps, batch %d, into %s\n",
               policy::to_string(config.method).c_str(), policy::to_string(config.mode).c_str(),
               config.steps, config.batch, out.c_str());
  const policy::TrainStatus last = policy::train(config, train_data, options);
  if (terminal) std::fprintf(stderr, "\n");
  std::printf("checkpoint %s: step %lld, loss %.4f, %.0f samples/s, %s\n", out.c_str(), last.step,
              last.loss, last.samples_per_s, format_duration(last.elapsed_s).c_str());
  if (held_out && !held_out->episodes().empty()) {
    const policy::HeldOutScores scores = policy::held_out_scores(out, *held_out);
    std::printf("held out: bc %s/%s (language/goal)", term(scores.bc_language, 4).c_str(),
                term(scores.bc_goal, 4).c_str());
    // gcbc and lcbc have no aligned encoders to retrieve with
    if (config.method != policy::Method::kGcbc && config.method != policy::Method::kLcbc) {
      std::printf(", temporal retrieval %.2f (chance %.3f), task retrieval %.2f (chance %.2f)",
                  scores.temporal, 1.0 / 64, scores.task, 1.0 / std::max(1, scores.tasks));
    }
    std::printf("\n");
  }
  return 0;
}

// How a failed policy episode went: whether the object a pick and place moves was ever lifted
// (its centre 3 cm above where it started), and whether the gripper stood still (under 1 cm of
// travel) over the last 10 steps, as a policy stuck between two actions does.
class FailureWatch {
 public:
  void observe(const sim::World& world, const std::string& object) {
    if (!object.empty()) {
      const double z = world.object_pose(object).position_m.z();
      if (!start_z_) start_z_ = z;
      rise_ = std::max(rise_, z - *start_z_);
    }
    recent_ee_.push_back(world.ee_position());
    if (recent_ee_.size() > kStallSteps + 1) recent_ee_.pop_front();
  }
  bool lifted() const { return rise_ > 0.03; }
  bool stalled() const {
    if (recent_ee_.size() <= kStallSteps) return false;
    double travel = 0;
    for (std::size_t i = 1; i < recent_ee_.size(); ++i) {
      travel += (recent_ee_[i] - recent_ee_[i - 1]).norm();
    }
    return travel < 0.01;
  }

 private:
  static constexpr std::size_t kStallSteps = 10;
  std::optional<double> start_z_;
  double rise_ = 0;
  std::deque<Eigen::Vector3d> recent_ee_;
};

// A step of --trace: the proprio after the step, the action that led to it and, for a pick and
// place, the moved object's grasp site and its yaw.
void write_trace_step(std::ofstream& out, const sim::World& world, const sim::Action& action,
                      const sim::TaskProgress& progress, const std::string& task,
                      const std::string& conditioning, std::uint64_t seed,
                      const std::string& moved) {
  nlohmann::json line = {{"task", task},          {"conditioning", conditioning},
                         {"seed", seed},          {"step", world.step_index()},
                         {"action", action},      {"proprio", world.proprio()},
                         {"success", progress.success}};
  if (!moved.empty()) {
    const Eigen::Vector3d grasp = world.site_position(moved + "_grasp");
    const Eigen::Matrix3d r = world.site_rotation(moved + "_grasp");
    line["grasp_site"] = {grasp.x(), grasp.y(), grasp.z()};
    line["grasp_yaw"] = std::atan2(r(1, 0), r(0, 0));
  }
  out << line.dump() << "\n";
}

// The first gate of issue 9: a policy's success on single-step tasks from seeds it was not
// trained on, conditioned on each task's instruction or on the scripted expert's final state
// from the same seed. Headless; `station eval` (issue 10) will build the full suite on it.
int run_policy_eval(int argc, char** argv) {
  Args args(argc, argv, 2,
            with_inference({"policy", "tasks", "seeds", "seed-start", "conditioning", "json", "video",
                            "threads", "trace", "expert-stages", "instruction"},
                           kInferenceFlags),
            with_inference({"staged-starts", "staged-by-expert", "random-placement"},
                           kInferenceSwitches));
  const fs::path checkpoint = args.text("policy");
  const policy::InferenceOptions reading = inference_options(args);
  auto policy = policy::Policy::load(checkpoint, "", reading);
  const policy::CheckpointInfo& info = policy->info();
  const sim::Scene scene = sim::load_scene(info.scene);
  const std::vector<std::string> eval_task_ids =
      args.has("tasks") ? task_ids(parse_task_list("tasks", args.text("tasks"), scene, TaskKinds::kAny))
                        : info.tasks;
  const long long seeds = args.integer("seeds", 50, 1, 100000);
  const long long first_seed = args.integer("seed-start", 1000);
  const std::string conditioning_flag = args.text(
      "conditioning", policy::takes_language(info.config.method) ? "language" : "goal");
  std::vector<std::string> conditionings;
  if (conditioning_flag == "both") {
    conditionings = {"language", "goal"};
  } else if (conditioning_flag == "language" || conditioning_flag == "goal") {
    conditionings = {conditioning_flag};
  } else {
    throw std::invalid_argument("--conditioning: expected language, goal or both, got '" +
                                conditioning_flag + "'");
  }
  policy::set_torch_threads(static_cast<int>(args.integer("threads", 1, 1, 256)));
  const std::optional<fs::path> video_dir =
      args.has("video") ? std::optional<fs::path>(args.text("video")) : std::nullopt;
  if (video_dir) fs::create_directories(*video_dir);
  // --trace: one JSON line per step of every episode, to see where a policy goes wrong
  std::ofstream trace;
  if (args.has("trace")) {
    trace.open(args.text("trace"));
    if (!trace) throw std::invalid_argument("--trace '" + args.text("trace") + "': cannot write it");
  }

  const auto expert_stages = static_cast<std::size_t>(args.integer("expert-stages", 0, 0, 16));
  // --staged-starts: start where the scene's staged starts draw (other tasks' goals already set
  // up), as the demonstrations of `station demos --staged-starts` do, and take the goal from the
  // same start; --staged-by-expert: the expert sets those goals up, as `station demos` does with it
  sim::EpisodeOptions start;
  start.staged_start = args.on("staged-starts");
  start.staged_by_expert = args.on("staged-by-expert");
  start.random_placement = args.on("random-placement");
  // every task found, and --expert-stages checked against each, before any episode runs
  std::vector<sim::Task> tasks;
  for (const auto& id : eval_task_ids) {
    tasks.push_back(sim::find_task(scene, id));
    sim::HandoverDriver(tasks.back(), expert_stages, *policy);
  }

  sim::World world(scene);
  std::unique_ptr<sim::Renderer> renderer;
  nlohmann::json table = nlohmann::json::array();
  std::printf("reading instructions: %s\n", describe(reading).c_str());
  std::printf("%-28s %-9s %8s %8s %7s  %s\n", "task", "cond", "success", "partial", "steps",
              "failures (pick and place: never lifted / lifted; stalled at the end)");
  for (const sim::Task& task : tasks) {
    const std::string& id = task.id;
    for (const auto& conditioning : conditionings) {
      int successes = 0, never_lifted = 0, lifted = 0, stalled = 0;
      double partial = 0, steps = 0;
      std::vector<long long> failed;
      nlohmann::json episodes = nlohmann::json::array();
      std::map<std::string, int> failure_reasons;
      // what the policy's first pick and place moves, to tell a failed grasp from a failed carry
      const std::string moved =
          expert_stages < task.expert.size() &&
                  task.expert[expert_stages].kind == sim::ExpertStep::Kind::kPickPlace
              ? task.expert[expert_stages].object
              : std::string();
      for (long long i = 0; i < seeds; ++i) {
        const auto seed = static_cast<std::uint64_t>(first_seed + i);
        if (conditioning == "goal") {
          sim::run_expert_episode(world, task, seed, /*record=*/false, start);
          policy->condition_on_goal(world);
        } else {
          // --instruction: a sentence of one's own for every task, scored by each task's predicate
          policy->condition_on_instruction(args.text("instruction", task.instruction));
        }
        sim::EpisodeOptions options = start;
        options.record = false;
        // the first seed of each task, on video and as a contact sheet, to watch
        const bool filmed = video_dir && i == 0;
        std::vector<sim::Image> frames;
        std::vector<std::string> captions;
        if (filmed && !renderer) renderer = std::make_unique<sim::Renderer>(world.model());
        FailureWatch watch;
        options.on_step = [&](const sim::World& w, const sim::Action& a, const sim::TaskProgress& p) {
          watch.observe(w, moved);
          if (trace.is_open()) write_trace_step(trace, w, a, p, id, conditioning, seed, moved);
          if (!filmed) return;
          frames.push_back(renderer->render(w.data(), "over_shoulder", 320, 240));
          captions.push_back("step " + std::to_string(w.step_index()) +
                             (p.success ? "  success" : "") +
                             (policy->chain() || policy->waypoints() ? "  " + policy->acting_on()
                                                                     : std::string()));
        };
        sim::HandoverDriver driver(task, expert_stages, *policy);
        const sim::EpisodeResult e = sim::run_episode(world, task, driver, seed, options);
        if (filmed && !frames.empty()) {
          const std::string stem =
              info.id + "-" + id + "-" + conditioning + "-s" + std::to_string(seed);
          sim::VideoWriter video(*video_dir / (stem + ".mp4"), world.options().control_hz, 320,
                                 240);
          for (const auto& frame : frames) video.write(frame);
          video.close();
          sim::write_png(sim::episode_sheet(frames, captions), (*video_dir / (stem + "-sheet.png")).string());
        }
        nlohmann::json episode = {{"seed", seed}, {"success", e.progress.success},
                                  {"partial", e.progress.partial}, {"steps", e.steps},
                                  {"staged_tasks", e.staged_tasks}};
        if (nlohmann::json plan = plan_json(*policy); !plan.is_null()) episode["plan"] = std::move(plan);
        episodes.push_back(std::move(episode));
        successes += e.progress.success ? 1 : 0;
        if (!e.progress.success) {
          failed.push_back(first_seed + i);
          ++failure_reasons[failure_reason(e)];
          if (!moved.empty()) ++(watch.lifted() ? lifted : never_lifted);
          stalled += watch.stalled() ? 1 : 0;
        }
        partial += e.progress.partial;
        steps += e.steps;
      }
      const double rate = static_cast<double>(successes) / static_cast<double>(seeds);
      std::printf("%-28s %-9s %4d/%-3lld %8.2f %7.1f  ", id.c_str(), conditioning.c_str(),
                  successes, seeds, partial / seeds, steps / seeds);
      if (!moved.empty()) std::printf("%d / %d; ", never_lifted, lifted);
      std::printf("%d stalled\n", stalled);
      for (const auto& [reason, count] : failure_reasons) {
        std::printf("    %d failed: %s\n", count, reason.c_str());
      }
      std::fflush(stdout);
      table.push_back({{"task", id}, {"conditioning", conditioning}, {"seeds", seeds},
                       {"first_seed", first_seed}, {"success_rate", rate},
                       {"mean_partial", partial / seeds}, {"mean_steps", steps / seeds},
                       {"failed_seeds", failed}, {"failed_stalled", stalled},
                       {"failure_reasons", failure_reasons}, {"episodes", episodes}});
      if (!moved.empty()) {
        table.back()["failed_never_lifted"] = never_lifted;
        table.back()["failed_lifted"] = lifted;
      }
    }
  }
  if (args.has("json")) {
    nlohmann::json out = {{"checkpoint", info},
                          {"inference", inference_json(reading)},
                          {"results", table}};
    std::ofstream(args.text("json")) << out.dump(1) << "\n";
  }
  return 0;
}

int run_policy_probe(int argc, char** argv) {
  Args args(argc, argv, 2, {"policy", "instruction", "json"}, {"paraphrases"});
  auto policy = policy::Policy::load(args.text("policy"));
  const policy::CheckpointInfo& info = policy->info();
  const sim::Scene scene = sim::load_scene(info.scene);
  const std::vector<sim::Task> tasks = sim::load_tasks(scene);
  const auto task_of = [&](const std::string& id) -> const sim::Task& {
    const auto it =
        std::find_if(tasks.begin(), tasks.end(), [&](const sim::Task& t) { return t.id == id; });
    if (it == tasks.end()) {
      throw std::invalid_argument("checkpoint '" + args.text("policy") + "' names task '" + id +
                                  "', which scene '" + info.scene + "' no longer has");
    }
    return *it;
  };
  // the rows: a researcher's sentences, or every multi-step task's instruction (and paraphrases)
  struct Probe {
    std::string task, instruction;
  };
  std::vector<Probe> probes;
  for (const std::string& text : args.texts("instruction")) probes.push_back({"", text});
  if (!probes.empty() && args.on("paraphrases")) {
    throw std::invalid_argument("--paraphrases probes the scene's multi-step tasks, not sentences "
                                "given with --instruction: give their rephrasings as more "
                                "--instruction flags");
  }
  if (probes.empty()) {
    for (const sim::Task& t : tasks) {
      if (!t.compositional) continue;
      probes.push_back({t.id, t.instruction});
      if (args.on("paraphrases")) {
        for (const std::string& p : t.paraphrases) probes.push_back({t.id, p});
      }
    }
  }
  if (probes.empty()) {
    throw std::invalid_argument("scene '" + info.scene +
                                "' has no multi-step task: give sentences with --instruction");
  }
  const auto cosine = [](const std::vector<float>& a, const std::vector<float>& b) {
    double dot = 0;
    for (std::size_t i = 0; i < a.size(); ++i) dot += static_cast<double>(a[i]) * b[i];
    return dot;  // both unit length
  };
  std::vector<std::vector<float>> columns;
  for (const std::string& id : info.tasks) {
    columns.push_back(policy->instruction_representation(task_of(id).instruction));
  }
  const std::set<std::string> known(info.vocabulary.begin(), info.vocabulary.end());

  std::printf("%s (%s): cosine of each instruction's xi to the xi of each training task's "
              "instruction\n\n| instruction | unknown words |",
              info.id.c_str(), policy::to_string(info.config.method).c_str());
  for (const std::string& id : info.tasks) std::printf(" %s |", id.c_str());
  std::printf(" nearest |\n|---|---|");
  for (std::size_t i = 0; i < info.tasks.size(); ++i) std::printf("---|");
  std::printf("---|\n");
  nlohmann::json rows = nlohmann::json::array();
  for (const Probe& probe : probes) {
    std::vector<std::string> unknown;
    for (const std::string& word : policy::Vocabulary::split(probe.instruction)) {
      if (!known.count(word)) unknown.push_back(word);
    }
    const std::vector<float> xi = policy->instruction_representation(probe.instruction);
    const std::string label =
        (probe.task.empty() ? "" : probe.task + ": ") + "\"" + probe.instruction + "\"";
    std::string unknown_text;
    for (const std::string& word : unknown) {
      unknown_text += (unknown_text.empty() ? "" : ", ") + word;
    }
    std::printf("| %s | %s |", label.c_str(), unknown.empty() ? "none" : unknown_text.c_str());
    nlohmann::json row = {{"instruction", probe.instruction}, {"unknown_words", unknown}};
    if (!probe.task.empty()) row["task"] = probe.task;
    std::size_t nearest = 0;
    std::vector<double> similarity;
    for (std::size_t c = 0; c < columns.size(); ++c) {
      similarity.push_back(cosine(xi, columns[c]));
      if (similarity[c] > similarity[nearest]) nearest = c;
      std::printf(" %.2f |", similarity[c]);
      row["cosine"][info.tasks[c]] = similarity[c];
    }
    std::printf(" %s |\n", info.tasks[nearest].c_str());
    row["nearest"] = info.tasks[nearest];
    rows.push_back(row);
  }
  if (args.has("json")) {
    std::ofstream out(args.text("json"));
    out << nlohmann::json{{"checkpoint", info}, {"probes", rows}}.dump(1) << "\n";
    if (!out) throw std::invalid_argument("--json '" + args.text("json") + "': cannot write it");
  }
  return 0;
}

}  // namespace tra::station
