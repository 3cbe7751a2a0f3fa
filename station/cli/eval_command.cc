// `station eval`: a suite of tasks, several checkpoints and conditionings, run headless in
// worker processes; every episode recorded, the table in the paper's shape written at the end.

#include <fcntl.h>
#include <signal.h>
#include <spawn.h>
#include <sys/prctl.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cstring>
#include <ctime>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <map>
#include <optional>
#include <sstream>
#include <stdexcept>
#include <string>
#include <thread>
#include <vector>

#include <nlohmann/json.hpp>

#include "base/args.h"
#include "base/clock.h"
#include "base/inference_flags.h"
#include "cli/commands.h"
#include "eval/plan.h"
#include "eval/runner.h"
#include "eval/table.h"
#include "policies/remote_policy.h"
#include "policy/policy.h"
#include "store/index.h"

extern char** environ;

namespace tra::station {

namespace {

namespace fs = std::filesystem;
using nlohmann::json;

// --seeds A-B and --episodes-per-task N: the first seed and how many
std::pair<std::uint64_t, int> seed_range(const Args& args) {
  std::uint64_t first = eval::kDefaultFirstSeed;
  int count = eval::kDefaultSeeds;
  if (args.has("seeds")) {
    std::tie(first, count) = eval::parse_seeds(args.text("seeds"));
  }
  if (args.has("episodes-per-task")) {
    const int n = static_cast<int>(args.integer("episodes-per-task", {}, 1, 100000));
    if (args.has("seeds") && n != count) {
      throw std::invalid_argument("--episodes-per-task " + std::to_string(n) + " and --seeds " +
                                  args.text("seeds") + " (" + std::to_string(count) +
                                  " seeds) disagree: give one of them");
    }
    count = n;
  }
  return {first, count};
}

std::string utc_run_id() {
  const std::time_t now = std::chrono::system_clock::to_time_t(std::chrono::system_clock::now());
  std::tm utc{};
  gmtime_r(&now, &utc);
  char text[32];
  std::strftime(text, sizeof text, "eval%Y%m%dT%H%M%S", &utc);
  return text;
}

// what the run folder keeps of each checkpoint, to notice one that changed before --resume
json checkpoint_marks(const eval::EvalPlan& plan) {
  json marks = json::array();
  for (const eval::EvalArm& arm : plan.arms) {
    marks.push_back({{"id", arm.info.id}, {"step", arm.info.step},
                     {"created_at", arm.info.created_at}});
  }
  return marks;
}

// the plan's episodes and groups that the request's shard runs
int shard_episodes(const eval::EvalPlan& plan) {
  return static_cast<int>(std::count_if(plan.episodes.begin(), plan.episodes.end(), [&](const auto& e) {
    return eval::in_shard(plan.request, e.group);
  }));
}
int shard_groups(const eval::EvalPlan& plan) {
  const eval::EvalRequest& r = plan.request;
  return plan.groups / r.shards + (r.shard < plan.groups % r.shards ? 1 : 0);
}

// An octo server keeps what /reset said; clients sharing one that does not keep it per session
// (workers, shards) would drive with each other's instructions and goals.
void refuse_shared_sessionless_servers(const eval::EvalPlan& plan) {
  for (const eval::EvalArm& arm : plan.arms) {
    if (!arm.remote || arm.remote->protocol != "octo") continue;
    if (keeps_sessions(*arm.remote) == false) {
      throw std::invalid_argument("--remote-policy '" + arm.remote->name + "': its server does not keep a " +
                                  "conditioning per session (GET /info has no \"sessions\": true), so " +
                                  "parallel workers or shards would condition each other's episodes: use " +
                                  "--workers 1 and no --shard");
    }
  }
}

// --run-id: it begins every episode's id and file name
std::string checked_run_id(const std::string& id) {
  if (!is_safe_name(id)) {
    throw std::invalid_argument("--run-id: expected 1 to 64 letters, digits, '-', '_' or '.' (not "
                                "first), got '" + id + "'");
  }
  return id;
}

pid_t spawn_worker(const fs::path& exe, const eval::RunFolder& folder, int worker, int workers,
                   const std::string& video) {
  fs::create_directories(folder.worker_log(worker).parent_path());
  std::vector<std::string> arguments = {exe.string(), "eval", "--out", folder.root.string(),
                                        "--worker", std::to_string(worker) + "/" + std::to_string(workers),
                                        "--video", video};
  std::vector<char*> argv;
  for (std::string& a : arguments) argv.push_back(a.data());
  argv.push_back(nullptr);
  posix_spawn_file_actions_t files;
  posix_spawn_file_actions_init(&files);
  const std::string log = folder.worker_log(worker).string();
  posix_spawn_file_actions_addopen(&files, STDOUT_FILENO, log.c_str(), O_WRONLY | O_CREAT | O_APPEND, 0644);
  posix_spawn_file_actions_adddup2(&files, STDOUT_FILENO, STDERR_FILENO);
  pid_t pid = 0;
  const int error = posix_spawn(&pid, exe.c_str(), &files, nullptr, argv.data(), environ);
  posix_spawn_file_actions_destroy(&files);
  if (error != 0) {
    throw std::runtime_error("cannot start an eval worker (" + exe.string() + "): " +
                             std::strerror(error));
  }
  return pid;
}

std::string last_lines(const fs::path& path, int lines) {
  std::ifstream in(path);
  std::vector<std::string> all;
  for (std::string line; std::getline(in, line);) all.push_back(line);
  std::string out;
  for (std::size_t i = all.size() > static_cast<std::size_t>(lines) ? all.size() - lines : 0;
       i < all.size(); ++i) {
    out += "    " + all[i] + "\n";
  }
  return out;
}

// "eval 37/160 · tra 18/20 · lcbc 3/17 · 1.21 episodes/s · ETA 1:42"
std::string progress_line(const eval::EvalPlan& plan, const std::map<int, eval::EpisodeRow>& rows,
                          int done_before, double elapsed_s) {
  std::map<std::string, std::pair<int, int>> per_method;  // successes, episodes
  std::vector<std::string> order;
  int done = 0, total = 0;
  for (const eval::PlannedEpisode& e : plan.episodes) {
    if (!eval::in_shard(plan.request, e.group)) continue;
    ++total;
    const std::string& method = plan.arms[static_cast<std::size_t>(e.arm)].method;
    if (!per_method.count(method)) order.push_back(method);
    auto& counts = per_method[method];
    const auto it = rows.find(e.index);
    if (it == rows.end()) continue;
    ++done;
    ++counts.second;
    counts.first += it->second.success ? 1 : 0;
  }
  std::string text = "eval " + std::to_string(done) + "/" + std::to_string(total);
  for (const std::string& m : order) {
    text += " · " + m + " " + std::to_string(per_method[m].first) + "/" +
            std::to_string(per_method[m].second);
  }
  const double rate = elapsed_s > 0 ? (done - done_before) / elapsed_s : 0.0;
  char tail[96];
  std::snprintf(tail, sizeof tail, " · %.2f episodes/s · ETA %s", rate,
                rate > 0 ? format_duration((total - done) / rate).c_str() : "--");
  return text + tail;
}

// The run's request and checkpoints as a Markdown bullet list, for the head of its table.
std::string run_summary(const eval::EvalPlan& plan, const std::map<int, eval::EpisodeRow>& rows) {
  const eval::EvalRequest& r = plan.request;
  std::ostringstream out;
  std::string suite;
  for (const std::string& n : r.suite) suite += (suite.empty() ? "" : ", ") + n;
  out << "- suite: " << suite << "\n"
      << "- seeds: " << r.first_seed << "-" << r.first_seed + r.seeds - 1 << "\n";
  if (r.physics != sim::Physics::kMuJoCo) out << "- physics: " << sim::to_string(r.physics) << "\n";
  if (r.shards > 1) {
    out << "- shard: " << r.shard << "/" << r.shards << " (the groups of a task and seed g with g mod "
        << r.shards << " = " << r.shard << ", of " << plan.groups << ")\n";
  }
  out
      << "- instructions: " << r.instructions << " (read: " << describe(r.inference) << ")\n"
      << "- goals: " << (r.goal_images.empty() ? "the scripted expert's end states" : r.goal_images)
      << "\n- checkpoints:\n";
  for (const eval::EvalArm& arm : plan.arms) {
    if (arm.remote) {
      out << "  - " << arm.info.id << " (a remote " << arm.remote->protocol << " server, every scene): http://"
          << arm.remote->host << ":" << arm.remote->port << arm.remote->base << "\n";
      continue;
    }
    out << "  - " << arm.info.id << " (" << arm.method << ", scene " << arm.info.scene << ", step "
        << arm.info.step << "): " << arm.checkpoint.string() << "\n";
  }
  int goals_missed = 0;
  for (const auto& [index, row] : rows) goals_missed += row.goal_met ? 0 : 1;
  if (goals_missed > 0) {
    out << "- " << goals_missed << " goal-conditioned episodes had a goal state in which the "
        << "scripted expert had not completed the task\n";
  }
  return out.str();
}

json checkpoints_json(const eval::EvalPlan& plan) {
  json out = json::array();
  for (const eval::EvalArm& arm : plan.arms) {
    json entry = {{"id", arm.info.id}, {"method", arm.method}, {"scene", arm.info.scene},
                  {"step", arm.info.step}, {"path", arm.checkpoint.string()}};
    if (arm.remote) {
      entry["remote"] = {{"protocol", arm.remote->protocol}, {"host", arm.remote->host},
                         {"port", arm.remote->port}, {"base", arm.remote->base}};
    }
    out.push_back(std::move(entry));
  }
  return out;
}

// table.md, table.json (the table's numbers plus `extra`) and chart.svg into `dir`; the Markdown
// on stdout. Returns the JSON and the SVG for the caller to keep elsewhere too.
std::pair<json, std::string> write_table_files(const fs::path& dir, const std::string& header,
                                               const eval::EvalTable& table, const json& extra) {
  const std::string markdown = header + "\n" + eval::to_markdown(table);
  json out = eval::to_json(table);
  out.update(extra);
  const std::string svg = eval::to_svg(table);
  std::ofstream(dir / "table.md") << markdown;
  std::ofstream(dir / "table.json") << out.dump(1) << "\n";
  std::ofstream(dir / "chart.svg") << svg;
  std::printf("%s", markdown.c_str());
  out["markdown"] = markdown;
  return {out, svg};
}

// Fills in the sub-goals, as each episode ended, of the outcomes still without them from the
// episode store the run recorded into: its index holds every episode's last progress, for runs
// from before this table counted sub-goals too. Outcomes it does not hold are left as they are,
// for another shard's store.
void add_sub_goals(std::vector<eval::EpisodeOutcome>& outcomes, const EpisodeIndex& store) {
  for (eval::EpisodeOutcome& o : outcomes) {
    if (!o.sub_goals.empty()) continue;
    const std::optional<EpisodeRow> episode = store.find(o.episode_id);
    if (!episode) continue;
    for (const sim::SubGoal& g : episode->summary.progress.sub_goals)
      o.sub_goals.push_back({g.description, g.met, sim::done_out_of_order(g)});
  }
}

// The same from the store in `dir`. A run copied without its episodes, or a store that cannot be
// opened, leaves the sub-goals out with a warning: the success counts stand without them.
void add_sub_goals(std::vector<eval::EpisodeOutcome>& outcomes, const fs::path& dir) {
  std::error_code error;
  if (!fs::is_directory(dir, error)) {
    std::fprintf(stderr, "warning: no episode store at %s: the table counts no sub-goals of its episodes\n",
                 dir.c_str());
    return;
  }
  try {
    add_sub_goals(outcomes, EpisodeIndex(dir));
  } catch (const std::exception& e) {
    std::fprintf(stderr, "warning: the table counts no sub-goals of the episodes in %s: %s\n", dir.c_str(),
                 e.what());
  }
}

// `store` indexes the run's episodes: their sub-goals go into the table
void write_tables(const eval::EvalPlan& plan, const std::map<int, eval::EpisodeRow>& rows,
                  const eval::RunFolder& folder, const EpisodeIndex& store) {
  std::vector<eval::EpisodeOutcome> outcomes = eval::outcomes_of(plan, rows);
  add_sub_goals(outcomes, store);
  auto [out, svg] = write_table_files(
      folder.root, "# station eval " + plan.request.run_id + "\n\n" + run_summary(plan, rows),
      eval::summarise(outcomes),
      {{"request", eval::request_json(plan.request)}, {"episodes", rows.size()}});

  // the store keeps the table too, with every episode of it, for the Episodes page's suite view
  out["checkpoints"] = checkpoints_json(plan);
  out["outcomes"] = json::array();
  for (const eval::EpisodeOutcome& o : outcomes) out["outcomes"].push_back(eval::outcome_json(o));
  // shards of one run may share a store: each keeps its own table there
  const eval::EvalRequest& r = plan.request;
  const std::string name = r.shards > 1 ? r.run_id + "-shard" + std::to_string(r.shard) + "of" +
                                              std::to_string(r.shards)
                                        : r.run_id;
  const fs::path kept = eval::suite_table_path(folder.episodes(), name);
  fs::create_directories(kept.parent_path());
  std::ofstream(kept) << out.dump() << "\n";
  std::ofstream(fs::path(kept).replace_extension(".svg")) << svg;
}

// A run as its folder's run.json describes it.
struct StoredRun {
  eval::RunFolder folder;
  json stored;  ///< run.json
  eval::EvalPlan plan;
};

// `what` names the flag the folder came from in errors
StoredRun read_run(eval::RunFolder folder, const std::string& what) {
  std::ifstream in(folder.request());
  if (!in) throw std::invalid_argument(what + ": '" + folder.request().string() + "' does not exist");
  json stored;
  try {
    stored = json::parse(in);
  } catch (const json::exception& e) {
    throw std::invalid_argument(what + ": '" + folder.request().string() + "': " + e.what());
  }
  if (!stored.is_object() || !stored.contains("request")) {
    throw std::invalid_argument(what + ": '" + folder.request().string() + "' holds no request");
  }
  // where the run records its episodes (runs from before it said: episodes/)
  folder.recordings = stored.value("recordings", std::string());
  eval::EvalPlan plan = eval::make_plan(eval::request_from_json(stored.at("request")));
  return {std::move(folder), std::move(stored), std::move(plan)};
}

int run_eval_worker(const Args& args, eval::RunFolder folder) {
  // a worker ends with the run that spawned it, however that ends (kill -9 of a station's job)
  ::prctl(PR_SET_PDEATHSIG, SIGKILL);
  if (::getppid() == 1) return 1;
  const std::vector<std::string> parts = split_list(args.text("worker"), '/');
  if (parts.size() != 2) throw std::invalid_argument("--worker: expected I/N");
  const int worker = std::stoi(parts[0]), workers = std::stoi(parts[1]);
  const StoredRun run = read_run(folder, "--out");
  policy::set_torch_threads(1);
  eval::WorkerOptions options;
  options.video = args.text("video", "policy");
  eval::run_worker(run.plan, run.folder, worker, workers, eval::read_rows(run.folder), options);
  return 0;
}

// the keys of two JSON objects whose values differ, for an error message
std::string differing_keys(const json& a, const json& b) {
  std::string keys;
  for (const auto& [key, value] : a.items()) {
    if (!b.contains(key) || b.at(key) != value) keys += (keys.empty() ? "" : ", ") + key;
  }
  for (const auto& [key, value] : b.items()) {
    if (!a.contains(key)) keys += (keys.empty() ? "" : ", ") + key;
  }
  return keys;
}

// `station eval merge DIR... --out OUT`: every shard of one run, each finished, in the table
// that the run unsharded gives
int run_eval_merge(int argc, char** argv) {
  int first_flag = 3;
  std::vector<std::string> dirs;
  for (; first_flag < argc && std::string(argv[first_flag]).rfind("--", 0) != 0; ++first_flag) {
    dirs.emplace_back(argv[first_flag]);
  }
  Args args(argc, argv, first_flag, {"out"});
  if (dirs.empty()) {
    throw std::invalid_argument("eval merge: name the shards' run folders: station eval merge DIR... --out DIR");
  }
  if (!args.has("out")) throw std::invalid_argument("--out DIR: where the merged table goes");
  // the request as the unsharded run would store it
  const auto whole = [](eval::EvalRequest r) {
    r.shard = 0;
    r.shards = 1;
    return r;
  };
  const auto without_run_id = [&](const eval::EvalRequest& r) {
    eval::EvalRequest w = whole(r);
    w.run_id.clear();
    return eval::request_json(w);
  };
  std::vector<StoredRun> shards;
  for (const std::string& dir : dirs) shards.push_back(read_run(eval::RunFolder{dir}, "eval merge '" + dir + "'"));
  const eval::EvalRequest& first = shards.front().plan.request;
  std::map<int, std::string> dir_of;
  std::map<int, eval::EpisodeRow> rows;
  json merged_shards = json::array();
  for (std::size_t i = 0; i < shards.size(); ++i) {
    const StoredRun& run = shards[i];
    const eval::EvalRequest& r = run.plan.request;
    const std::string name = "'" + dirs[i] + "' (shard " + std::to_string(r.shard) + "/" +
                             std::to_string(r.shards) + ")";
    if (const std::string keys = differing_keys(without_run_id(first), without_run_id(r)); !keys.empty()) {
      throw std::invalid_argument("eval merge: " + name + " is not a shard of the run of '" + dirs[0] +
                                  "': its request differs in " + keys);
    }
    if (run.stored.value("checkpoints", json()) != shards.front().stored.value("checkpoints", json())) {
      throw std::invalid_argument("eval merge: " + name + " ran other checkpoints (or other versions of "
                                  "them) than '" + dirs[0] + "'");
    }
    if (r.shards != first.shards) {
      throw std::invalid_argument("eval merge: " + name + " is one of " + std::to_string(r.shards) +
                                  " shards, '" + dirs[0] + "' one of " + std::to_string(first.shards));
    }
    if (const auto [it, added] = dir_of.emplace(r.shard, dirs[i]); !added) {
      throw std::invalid_argument("eval merge: " + name + " and '" + it->second + "' are the same shard");
    }
    int done = 0;
    for (const auto& [index, row] : eval::read_rows(run.folder)) {
      if (index < 0 || index >= static_cast<int>(run.plan.episodes.size()) ||
          !eval::in_shard(r, run.plan.episodes[static_cast<std::size_t>(index)].group)) {
        continue;
      }
      rows[index] = row;
      ++done;
    }
    if (const int planned = shard_episodes(run.plan); done < planned) {
      throw std::invalid_argument("eval merge: " + name + " has " + std::to_string(done) + " of its " +
                                  std::to_string(planned) + " episodes: `station eval --out " +
                                  dirs[i] + " --resume` finishes it");
    }
    merged_shards.push_back({{"shard", r.shard}, {"dir", fs::absolute(dirs[i]).string()},
                             {"run_id", r.run_id}, {"episodes", done}});
  }
  std::string given;
  for (const auto& [shard, dir] : dir_of) given += (given.empty() ? "" : ", ") + std::to_string(shard);
  for (int shard = 0; shard < first.shards; ++shard) {
    if (!dir_of.count(shard)) {
      throw std::invalid_argument("eval merge: shard " + std::to_string(shard) + "/" +
                                  std::to_string(first.shards) + " is missing (given: " + given + ")");
    }
  }

  eval::EvalPlan plan = shards.front().plan;
  plan.request = whole(first);
  std::ostringstream header;
  header << "# station eval " << plan.request.run_id << ": " << first.shards << " shards merged\n\n";
  for (const json& shard : merged_shards) {
    header << "- shard " << shard["shard"].get<int>() << "/" << first.shards << " (run "
           << shard["run_id"].get<std::string>() << "): " << shard["dir"].get<std::string>() << "\n";
  }
  std::vector<eval::EpisodeOutcome> outcomes = eval::outcomes_of(plan, rows);
  for (const StoredRun& shard : shards) add_sub_goals(outcomes, shard.folder.episodes());
  json extra = {{"request", eval::request_json(plan.request)}, {"episodes", rows.size()},
                {"shards", merged_shards}, {"checkpoints", checkpoints_json(plan)},
                {"outcomes", json::array()}};
  for (const eval::EpisodeOutcome& o : outcomes) extra["outcomes"].push_back(eval::outcome_json(o));
  const fs::path out = args.text("out");
  fs::create_directories(out);
  write_table_files(out, header.str() + run_summary(plan, rows), eval::summarise(outcomes), extra);
  return 0;
}

}  // namespace

int run_eval(int argc, char** argv) {
  if (argc > 2 && std::string(argv[2]) == "merge") return run_eval_merge(argc, argv);
  Args args(argc, argv, 2,
            with_inference({"suite", "policy", "remote-policy", "conditioning", "episodes-per-task",
                            "seeds", "workers", "out", "instructions", "mode", "video", "worker",
                            "recordings", "goal-images", "shard", "run-id", "physics"},
                           kInferenceFlags),
            with_inference({"resume"}, kInferenceSwitches));
  if (!args.has("out")) throw std::invalid_argument("--out DIR: where the run's episodes and tables go");
  eval::RunFolder folder{args.text("out")};
  if (args.has("worker")) return run_eval_worker(args, folder);

  // a resumed run records as it began unless told otherwise
  std::string video = args.text("video", "policy");
  eval::check_worker_options({video, {}});
  const int workers = static_cast<int>(args.integer("workers", 2, 1, 64));
  eval::EvalPlan plan;
  if (args.on("resume")) {
    for (const char* flag : {"suite", "policy", "remote-policy", "conditioning", "episodes-per-task", "seeds",
                             "instructions", "mode", "recordings", "goal-images", "shard", "run-id", "physics",
                             "clause-steps", "clause-lead", "plain", "no-wordnet", "no-chain", "waypoints"}) {
      if (args.on(flag)) {
        throw std::invalid_argument(std::string("--resume goes on with the run's own request; drop --") + flag);
      }
      if (args.has(flag)) {
        throw std::invalid_argument(std::string("--resume goes on with the run's own request; drop --") + flag);
      }
    }
    StoredRun run = read_run(folder, "--resume");
    const json then = run.stored.value("checkpoints", json());
    if (checkpoint_marks(run.plan) != then) {
      throw std::invalid_argument("--resume: a checkpoint changed since the run began (" +
                                  then.dump() + " then, " + checkpoint_marks(run.plan).dump() + " now)");
    }
    if (!args.has("video")) video = run.stored.value("video", video);
    folder = std::move(run.folder);
    plan = std::move(run.plan);
  } else {
    if (fs::exists(folder.request())) {
      throw std::invalid_argument("--out '" + folder.root.string() +
                                  "' holds a run already: --resume goes on with it");
    }
    eval::EvalRequest request;
    request.run_id = args.has("run-id") ? checked_run_id(args.text("run-id")) : utc_run_id();
    if (args.has("shard")) std::tie(request.shard, request.shards) = eval::parse_shard(args.text("shard"));
    if (!args.has("suite")) throw std::invalid_argument("--suite: name a suite or tasks");
    request.suite = split_list(args.text("suite"));
    for (const std::string& p : args.texts("policy")) request.checkpoints.emplace_back(p);
    request.remote_policies = args.texts("remote-policy");
    const std::string conditioning = args.text("conditioning", "both");
    request.conditionings = conditioning == "both" ? std::vector<std::string>{"language", "goal"}
                                                   : std::vector<std::string>{conditioning};
    std::tie(request.first_seed, request.seeds) = seed_range(args);
    request.instructions = args.text("instructions", "task");
    request.mode = args.text("mode", "");
    request.goal_images = args.text("goal-images", "");
    request.physics = sim::parse_physics(args.text("physics", "mujoco"));
    request.inference = inference_options(args);
    plan = eval::make_plan(request);
    if (args.has("recordings")) folder.recordings = fs::absolute(args.text("recordings"));
  }
  const int spawned = std::min(workers, shard_groups(plan));
  if (spawned > 1 || plan.request.shards > 1) refuse_shared_sessionless_servers(plan);
  // opened before anything is written, so that a store it cannot use fails a new run cleanly
  EpisodeIndex store(folder.episodes());
  if (!args.on("resume")) {
    fs::create_directories(folder.root);
    std::ofstream(folder.request()) << json{{"request", eval::request_json(plan.request)},
                                            {"checkpoints", checkpoint_marks(plan)},
                                            {"recordings", folder.recordings.string()},
                                            {"video", video}}
                                           .dump(1)
                                    << "\n";
  }
  std::map<int, eval::EpisodeRow> rows = eval::read_rows(folder);
  const int done_before = static_cast<int>(rows.size());
  const int planned = shard_episodes(plan);
  const std::string sharded = plan.request.shards > 1
                                  ? " (shard " + std::to_string(plan.request.shard) + "/" +
                                        std::to_string(plan.request.shards) + " of " +
                                        std::to_string(plan.episodes.size()) + ")"
                                  : "";
  std::fprintf(stderr, "eval %s: %d episodes%s (%d done), %zu checkpoints, %d workers, into %s\n",
               plan.request.run_id.c_str(), planned, sharded.c_str(), done_before, plan.arms.size(),
               spawned, folder.root.string().c_str());
  const fs::path exe = fs::read_symlink("/proc/self/exe");
  std::vector<pid_t> children;
  if (done_before < planned) {
    for (int w = 0; w < spawned; ++w) children.push_back(spawn_worker(exe, folder, w, spawned, video));
  }
  const bool in_place = ::isatty(::fileno(stderr)) == 1;
  const auto started = std::chrono::steady_clock::now();
  std::vector<int> failed;
  auto last_print = started;
  for (std::size_t running = children.size(); running > 0;) {
    std::this_thread::sleep_for(std::chrono::milliseconds(250));
    for (pid_t& pid : children) {
      if (pid <= 0) continue;
      int status = 0;
      if (waitpid(pid, &status, WNOHANG) == pid) {
        if (!WIFEXITED(status) || WEXITSTATUS(status) != 0) {
          failed.push_back(static_cast<int>(&pid - children.data()));
        }
        pid = 0;
        --running;
      }
    }
    const auto now = std::chrono::steady_clock::now();
    if (in_place || now - last_print > std::chrono::seconds(10) || running == 0) {
      rows = eval::read_rows(folder);
      const std::string line = progress_line(
          plan, rows, done_before, std::chrono::duration<double>(now - started).count());
      if (in_place) {
        std::fprintf(stderr, "\r%s\033[K", line.c_str());
      } else {
        std::fprintf(stderr, "%s\n", line.c_str());
      }
      last_print = now;
    }
  }
  if (in_place) std::fprintf(stderr, "\n");
  rows = eval::read_rows(folder);
  if (!failed.empty()) {
    std::string message = "eval: " + std::to_string(failed.size()) + " worker(s) failed; " +
                          std::to_string(rows.size()) + " episodes are recorded, and --resume " +
                          "goes on from them.";
    for (const int w : failed) {
      message += "\n  worker " + std::to_string(w) + " (" + folder.worker_log(w).string() +
                 "):\n" + last_lines(folder.worker_log(w), 5);
    }
    throw std::runtime_error(message);
  }
  const ReconcileReport indexed = store.reconcile();
  write_tables(plan, rows, folder, store);
  std::fprintf(stderr,
               "episodes %zu in %s (%d newly indexed): `station serve --recordings %s` replays "
               "and scores them\n",
               rows.size(), store.dir().c_str(), indexed.indexed, store.dir().c_str());
  return 0;
}

int run_eval_table(int argc, char** argv) {
  Args args(argc, argv, 2, {"run", "out"});
  const std::vector<std::string> dirs = args.texts("run");
  if (dirs.empty()) throw std::invalid_argument("--run DIR: name at least one eval run's folder");
  if (!args.has("out")) throw std::invalid_argument("--out DIR: where the combined table goes");
  std::vector<eval::EpisodeOutcome> outcomes;
  // an episode is one checkpoint on one task, conditioning and seed: no run may repeat another's
  std::map<std::string, std::string> first_run_of;
  std::ostringstream header;
  header << "# station eval-table\n\n";
  json runs = json::array();
  for (const std::string& dir : dirs) {
    const StoredRun run = read_run(eval::RunFolder{dir}, "--run '" + dir + "'");
    const std::map<int, eval::EpisodeRow> rows = eval::read_rows(run.folder);
    std::vector<eval::EpisodeOutcome> run_outcomes = eval::outcomes_of(run.plan, rows);
    add_sub_goals(run_outcomes, run.folder.episodes());
    for (const eval::EpisodeOutcome& o : run_outcomes) {
      const std::string key = o.scene + ":" + o.task + " " + o.checkpoint + " " + o.conditioning +
                              " seed " + std::to_string(o.seed);
      const auto [it, added] = first_run_of.emplace(key, dir);
      if (!added) {
        throw std::invalid_argument("--run '" + dir + "': episode " + key + " is in --run '" +
                                    it->second + "' too; a table counts each episode once");
      }
      outcomes.push_back(o);
    }
    header << "## run " << run.plan.request.run_id << " (" << dir << "): " << rows.size() << " of "
           << run.plan.episodes.size() << " episodes\n\n"
           << run_summary(run.plan, rows) << "\n";
    runs.push_back({{"dir", fs::absolute(dir).string()}, {"request", eval::request_json(run.plan.request)},
                    {"checkpoints", checkpoints_json(run.plan)}, {"episodes", rows.size()},
                    {"planned", run.plan.episodes.size()}});
  }
  // runs come in any order; their sets go in the paper's (A one-step, B, C, D), tasks as met
  std::stable_sort(outcomes.begin(), outcomes.end(),
                   [](const eval::EpisodeOutcome& a, const eval::EpisodeOutcome& b) { return a.set < b.set; });
  const fs::path out = args.text("out");
  fs::create_directories(out);
  json extra = {{"runs", runs}, {"episodes", outcomes.size()}, {"outcomes", json::array()}};
  for (const eval::EpisodeOutcome& o : outcomes) extra["outcomes"].push_back(eval::outcome_json(o));
  write_table_files(out, header.str(), eval::summarise(outcomes), extra);
  return 0;
}

}  // namespace tra::station
