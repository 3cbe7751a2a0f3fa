// The episode store's commands: index, replay, export, rescore.

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <limits>
#include <map>
#include <memory>
#include <optional>
#include <stdexcept>
#include <string>
#include <tuple>

#include <nlohmann/json.hpp>

#include "base/args.h"
#include "cli/commands.h"
#include "eval/arena.h"
#include "sim/base/error.h"
#include "sim/episodes/episode_file.h"
#include "sim/physics/world.h"
#include "sim/tasks/task.h"
#include "store/index.h"
#include "store/records.h"
#include "store/replay.h"
#include "store/rescore.h"

namespace tra::station {
namespace {

namespace fs = std::filesystem;

constexpr const char* kDefaultRecordings = "recordings";

void print_report(const char* what, const ReconcileReport& report) {
  std::printf("%s: %d indexed, %d removed, %d temporaries deleted, %zu unreadable\n", what,
              report.indexed, report.removed, report.temporaries_deleted, report.unreadable.size());
  for (const auto& reason : report.unreadable) std::printf("  unreadable: %s\n", reason.c_str());
  if (!report.database_recovered.empty()) {
    std::printf("  corrupt index: %s\n", report.database_recovered.c_str());
  }
}

// an episode given on the command line: an id in `recordings`, or a path to an episode file
fs::path resolve_episode(const std::string& episode, const fs::path& recordings) {
  if (!sim::is_valid_episode_id(episode)) return episode;
  const fs::path file = recordings / (episode + ".h5");
  std::error_code error;
  if (!fs::is_regular_file(file, error)) {
    throw sim::InputError("episode '" + episode + "': no file " + file.filename().string() +
                          " in " + recordings.string());
  }
  return file;
}

std::optional<std::string> optional_text(const Args& args, const std::string& flag) {
  return args.has(flag) ? std::optional<std::string>(args.text(flag)) : std::nullopt;
}

// "--scene drawer --success true", or "(no filter)"
std::string describe(const EpisodeFilter& filter) {
  std::string out;
  auto add = [&](const char* flag, const std::optional<std::string>& value) {
    if (value) out += std::string(out.empty() ? "" : " ") + "--" + flag + " " + *value;
  };
  add("scene", filter.scene);
  add("task", filter.task);
  add("driver", filter.driver);
  add("kind", filter.kind);
  if (filter.success) add("success", *filter.success ? "true" : "false");
  return out.empty() ? "(no filter)" : out;
}

// the filter's set fields, e.g. {"scene": "drawer", "success": true}
nlohmann::json filter_json(const EpisodeFilter& filter) {
  nlohmann::json out = nlohmann::json::object();
  for (const auto& [key, value] :
       {std::pair{"scene", filter.scene}, std::pair{"task", filter.task},
        std::pair{"driver", filter.driver}, std::pair{"kind", filter.kind}}) {
    if (value) out[key] = *value;
  }
  if (filter.success) out["success"] = *filter.success;
  return out;
}

void write_text_atomically(const fs::path& path, const std::string& text) {
  std::string name = ".";  // built step by step: GCC 12 warns falsely on "." + string + ".tmp"
  name += path.filename().string();
  name += ".tmp";
  const fs::path temporary = path.parent_path() / name;
  {
    std::ofstream out(temporary, std::ios::trunc);
    out << text;
    if (!out.flush()) throw std::runtime_error("cannot write " + temporary.string());
  }
  fs::rename(temporary, path);
}

}  // namespace

int run_index(int argc, char** argv) {
  Args args(argc, argv, 2, {"recordings"}, {"rebuild"});
  EpisodeIndex index(args.text("recordings", kDefaultRecordings));
  std::printf("index %s\n", (index.dir() / "index.sqlite").c_str());
  print_report("opened", index.opened_report());
  if (args.on("rebuild")) print_report("rebuilt", index.rebuild());

  const std::vector<TaskDriverStats> stats = index.stats();
  int episodes = 0;
  if (!stats.empty()) {
    std::printf("%-24s %-34s %-20s %8s %8s %8s %8s\n", "scene", "task", "driver", "episodes",
                "success", "partial", "human");
  }
  for (const auto& st : stats) {
    const std::string human =
        std::to_string(st.human_successes) + "/" + std::to_string(st.human_scored);
    std::printf("%-24s %-34s %-20s %8d %7.0f%% %8.2f %8s\n", st.scene.c_str(), st.task.c_str(),
                st.driver.c_str(), st.episodes, 100.0 * st.successes / st.episodes, st.mean_partial,
                human.c_str());
    episodes += st.episodes;
  }
  std::printf("%d episodes\n", episodes);
  return 0;
}

int run_replay(int argc, char** argv) {
  if (argc < 3 || std::string(argv[2]).starts_with("--")) {
    throw std::invalid_argument("needs an EPISODE: an episode id or the path of an .h5 file");
  }
  Args args(argc, argv, 3, {"recordings"});
  const fs::path file = resolve_episode(argv[2], args.text("recordings", kDefaultRecordings));
  const sim::EpisodeRecord record = sim::read_episode_file(file);
  const ReplayReport report = replay_episode(record);
  const char* id = record.summary.id.c_str();
  if (report.error) {
    std::printf("replay %s: step %d failed: %s\n", id, report.steps, report.error->c_str());
    return 1;
  }
  if (report.first_mismatch) {
    const int t = *report.first_mismatch;
    std::printf(
        "replay %s: state %d (%s) differs from the recording: %d values, largest "
        "difference %.17g at value %d\n",
        id, t, t == 0 ? "the start" : ("after step " + std::to_string(t - 1)).c_str(),
        report.values_differing, report.largest_difference, report.largest_difference_index);
    return 1;
  }
  std::printf("replay %s: %d steps, all %d states match\n", id, report.steps,
              report.states_compared);
  return 0;
}

int run_export(int argc, char** argv) {
  Args args(argc, argv, 2, {"recordings", "out", "scene", "task", "driver", "kind", "success"});
  const fs::path out = args.text("out");
  EpisodeFilter filter;
  filter.scene = optional_text(args, "scene");
  filter.task = optional_text(args, "task");
  filter.driver = optional_text(args, "driver");
  filter.kind = optional_text(args, "kind");
  if (args.has("success")) {
    const std::string success = args.text("success");
    if (success != "true" && success != "false") {
      throw std::invalid_argument("--success: expected true or false, got '" + success + "'");
    }
    filter.success = success == "true";
  }
  filter.limit = std::numeric_limits<int>::max();

  EpisodeIndex index(args.text("recordings", kDefaultRecordings));
  if (fs::weakly_canonical(out) == fs::weakly_canonical(index.dir())) {
    throw std::invalid_argument("--out: must not be the recordings folder " + index.dir().string());
  }
  std::vector<EpisodeRow> rows = index.list(filter);
  if (rows.empty()) {
    throw sim::InputError("no episodes in " + index.dir().string() + " match " + describe(filter));
  }
  std::reverse(rows.begin(), rows.end());  // oldest first

  fs::create_directories(out);
  sim::DatasetFileWriter writer(out / "dataset.h5");
  nlohmann::json episodes = nlohmann::json::array();
  std::map<std::string, int> per_task;
  std::int64_t samples = 0;
  int successes = 0;
  std::optional<sim::EpisodeSummary> first;
  for (const EpisodeRow& row : rows) {
    const sim::EpisodeRecord record = sim::read_episode_file(row.file);
    const sim::EpisodeSummary& s = record.summary;
    if (!first) first = s;
    if (s.cameras != first->cameras || s.frame_width != first->frame_width ||
        s.frame_height != first->frame_height) {
      throw sim::InputError("episode '" + s.id + "' has other cameras or frame sizes than '" +
                            first->id + "'; export them separately (e.g. by --driver)");
    }
    episodes.push_back({{"demo", "demo_" + std::to_string(writer.episodes())},
                        {"id", s.id},
                        {"scene", s.scene},
                        {"task", s.task},
                        {"instruction", s.instruction},
                        {"driver", s.driver},
                        {"kind", s.kind},
                        {"seed", s.seed},
                        {"steps", s.steps},
                        {"success", s.progress.success},
                        {"partial", s.progress.partial}});
    writer.add(record);
    samples += s.steps;
    successes += s.progress.success ? 1 : 0;
    ++per_task[s.scene + "/" + s.task];
  }
  writer.commit();

  const nlohmann::json manifest = {
      {"dataset", "dataset.h5"},
      {"created_at", sim::format_utc_timestamp(std::chrono::system_clock::now())},
      {"recordings", index.dir().string()},
      {"filter", filter_json(filter)},
      {"action_dim", std::tuple_size_v<sim::Action>},
      {"proprio_dim", std::tuple_size_v<sim::Proprio>},
      {"cameras", first->cameras},
      {"frame_width", first->frame_width},
      {"frame_height", first->frame_height},
      {"control_hz", first->control_hz},
      {"counts",
       {{"episodes", rows.size()},
        {"samples", samples},
        {"successes", successes},
        {"per_task", per_task}}},
      {"episodes", episodes}};
  write_text_atomically(out / "manifest.json", manifest.dump(1) + "\n");
  std::printf("exported %zu episodes (%lld samples, %d successful) to %s and %s\n", rows.size(),
              static_cast<long long>(samples), successes, (out / "dataset.h5").c_str(),
              (out / "manifest.json").c_str());
  return 0;
}

int run_leaderboard(int argc, char** argv) {
  Args args(argc, argv, 2, {"recordings", "scene", "format"});
  const std::string format = args.text("format", "markdown");
  if (format != "markdown" && format != "json") {
    throw std::invalid_argument("--format: expected markdown or json, got '" + format + "'");
  }
  const std::filesystem::path store = args.text("recordings", kDefaultRecordings);
  if (!std::filesystem::is_directory(store)) {
    throw std::invalid_argument("--recordings: '" + store.string() + "' is not an episode store");
  }
  const RecordStore comparisons(store, "arena");
  for (const std::string& problem : comparisons.unreadable()) {
    std::fprintf(stderr, "leaderboard: warning: left out %s\n", problem.c_str());
  }
  const nlohmann::json board = eval::arena_leaderboard(comparisons.all(), args.text("scene", ""));
  std::printf("%s", format == "json" ? (board.dump(1) + "\n").c_str() : eval::leaderboard_markdown(board).c_str());
  return 0;
}

int run_rescore(int argc, char** argv) {
  Args args(argc, argv, 2, {"recordings", "scene", "task"});
  EpisodeIndex index(args.text("recordings", kDefaultRecordings));
  EpisodeFilter filter;
  filter.scene = optional_text(args, "scene");
  filter.task = optional_text(args, "task");
  filter.limit = std::numeric_limits<int>::max();
  std::map<std::string, std::unique_ptr<sim::World>> worlds;
  std::map<std::string, std::vector<sim::Task>> tasks;
  int rescored = 0, changed = 0, failed = 0;
  for (const EpisodeRow& row : index.list(filter)) {
    const sim::EpisodeSummary& s = row.summary;
    if (!s.scored) continue;  // run without a task it meant: nothing to score it against
    try {
      if (!worlds.count(s.scene)) {
        const sim::Scene scene = sim::load_scene(s.scene);
        worlds[s.scene] = std::make_unique<sim::World>(scene);
        tasks[s.scene] = sim::load_tasks(scene);
      }
      const auto& known = tasks[s.scene];
      const auto task = std::find_if(known.begin(), known.end(),
                                     [&](const sim::Task& t) { return t.id == s.task; });
      if (task == known.end()) {
        throw sim::InputError("scene '" + s.scene + "' has no task '" + s.task + "' any more");
      }
      const sim::EpisodeRecord record =
          sim::read_episode_file(row.file, sim::EpisodeContent::kWithoutFrames);
      const Rescore rescore = rescore_episode(record, *task, *worlds[s.scene]);
      write_rescore(index.dir(), s.id, rescore);
      sim::EpisodeSummary summary = record.summary;
      apply_rescore(summary, rescore);
      index.add(summary);
      const auto& recorded = summary.recorded_score->progress;
      const bool differs = recorded.success != rescore.progress.success;
      ++rescored;
      changed += differs ? 1 : 0;
      std::printf("%s  v%d %s %.2f -> v%d %s %.2f%s\n", s.id.c_str(),
                  summary.recorded_score->predicate_version, recorded.success ? "success" : "fail",
                  recorded.partial, rescore.predicate_version,
                  rescore.progress.success ? "success" : "fail", rescore.progress.partial,
                  differs ? "  (changed)" : "");
    } catch (const sim::InputError& e) {
      ++failed;
      std::fprintf(stderr, "%s: not rescored: %s\n", s.id.c_str(), e.what());
    }
  }
  std::printf("%d rescored with predicate version %d, %d changed success, %d failed\n", rescored,
              sim::kPredicateVersion, changed, failed);
  return failed > 0 ? 1 : 0;
}

}  // namespace tra::station
