#include "eval/arena.h"

#include <sys/wait.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <condition_variable>
#include <iomanip>
#include <map>
#include <mutex>
#include <random>
#include <sstream>
#include <stdexcept>
#include <thread>

#include "eval/child_process.h"
#include "eval/leaderboard.h"
#include "eval/plan.h"
#include "eval/runner.h"
#include "eval/suite.h"
#include "base/utf8.h"
#include "sim/episodes/episode_file.h"
#include "store/records.h"

namespace tra::station::eval {
namespace {

namespace fs = std::filesystem;
using nlohmann::json;

constexpr std::uint64_t kFirstArenaSeed = 3'000'000;
constexpr std::uint64_t kArenaSeeds = 1'000'000;
constexpr std::size_t kMaxNoteBytes = 2000;
constexpr std::size_t kMaxNameBytes = 200;
constexpr std::size_t kMaxInstructionBytes = 500;
// below the live session, above a job: an evaluator waits for the comparison
constexpr int kArenaNiceness = 5;

std::string now_utc() { return sim::format_utc_timestamp(std::chrono::system_clock::now()); }

std::string string_field(const json& request, const char* name, const std::string& fallback, std::size_t max_bytes) {
  const auto it = request.find(name);
  if (it == request.end() || it->is_null()) return fallback;
  if (!it->is_string()) throw std::invalid_argument(std::string("'") + name + "' must be a string");
  const std::string text = it->get<std::string>();
  if (text.size() > max_bytes) {
    throw std::invalid_argument(std::string("'") + name + "' is over " + std::to_string(max_bytes) + " bytes");
  }
  if (valid_utf8(text) != text) throw std::invalid_argument(std::string("'") + name + "' is not UTF-8");
  return text;
}

void refuse_unknown_fields(const json& request, const std::vector<std::string>& fields, const std::string& what) {
  if (!request.is_object()) throw std::invalid_argument(what + " must be a JSON object");
  for (const auto& [key, value] : request.items()) {
    if (std::find(fields.begin(), fields.end(), key) == fields.end()) {
      std::string names;
      for (const std::string& f : fields) names += (names.empty() ? "" : ", ") + f;
      throw std::invalid_argument("unknown field '" + key + "' (" + what + " has " + names + ")");
    }
  }
}

bool takes(const StationPolicy& p, const std::string& scene, const std::string& conditioning) {
  return (p.scene.empty() || p.scene == scene) &&
         std::find(p.conditionings.begin(), p.conditionings.end(), conditioning) != p.conditionings.end();
}

// the judged comparisons of `scene` ("" every scene) as outcomes, and each policy's scores
struct Judged {
  std::vector<PairOutcome> outcomes;
  std::map<std::string, std::vector<double>> human_scores;
  std::map<std::string, std::pair<int, int>> automatic;  // successes, episodes
};

Judged judged_of(const std::vector<json>& comparisons, const std::string& scene) {
  Judged out;
  for (const json& c : comparisons) {
    if (c.value("state", "") != "judged" || (!scene.empty() && c.value("scene", "") != scene)) continue;
    const std::string a = c["assignment"]["A"], b = c["assignment"]["B"];
    const std::string preference = c["verdict"]["preference"];
    out.outcomes.push_back({a, b, preference == "A"   ? PairOutcome::Winner::kFirst
                                  : preference == "B" ? PairOutcome::Winner::kSecond
                                                      : PairOutcome::Winner::kTie});
    out.human_scores[a].push_back(c["verdict"]["score_a"].get<double>());
    out.human_scores[b].push_back(c["verdict"]["score_b"].get<double>());
    for (const auto& [label, policy] : {std::pair{"A", a}, std::pair{"B", b}}) {
      auto& [successes, episodes] = out.automatic[policy];
      successes += c["automatic"][label].value("success", false) ? 1 : 0;
      ++episodes;
    }
  }
  return out;
}

json board_of(const Judged& judged) {
  const BradleyTerryFit fit = fit_bradley_terry(judged.outcomes);
  json rows = json::array();
  for (const Rating& r : fit.ratings) {
    const auto& scores = judged.human_scores.at(r.policy);
    double mean = 0;
    for (const double s : scores) mean += s / static_cast<double>(scores.size());
    const auto& [successes, episodes] = judged.automatic.at(r.policy);
    rows.push_back({{"policy", r.policy},
                    {"strength", r.strength},
                    {"standard_error", r.standard_error},
                    {"interval", {r.strength - 1.96 * r.standard_error, r.strength + 1.96 * r.standard_error}},
                    {"comparisons", r.comparisons},
                    {"wins", r.wins},
                    {"losses", r.losses},
                    {"ties", r.ties},
                    {"automatic_success_rate", episodes ? static_cast<double>(successes) / episodes : 0.0},
                    {"episodes", episodes},
                    {"mean_human_score", mean}});
  }
  return {{"policies", rows},
          {"comparisons", judged.outcomes.size()},
          {"tie_parameter", fit.tie_parameter},
          {"converged", fit.converged}};
}

}  // namespace

struct Arena::Impl {
  ArenaOptions options;
  RecordStore records;
  mutable std::mutex mutex;
  std::condition_variable wake;
  std::optional<json> pending;  // the comparison the thread is to run
  bool running = false;
  bool stopping = false;
  std::mt19937_64 random{std::random_device{}()};
  std::thread thread;

  explicit Impl(ArenaOptions o) : options(std::move(o)), records(options.store, "arena") {
    if (options.station.empty()) options.station = fs::read_symlink("/proc/self/exe");
    // a comparison that was running when the station stopped has lost its process
    for (json c : records.all()) {
      if (c.value("state", "") == "running") {
        c["state"] = "failed";
        c["error"] = "the station stopped while it ran";
        records.put(c);
      }
    }
  }

  void save(const json& comparison) {
    records.put(comparison);
    if (options.on_change) options.on_change(shown(comparison));
  }

  void run(json c) {
    const std::string id = c["id"];
    const fs::path folder = records.folder() / id;
    const RunFolder run(folder / "run");
    fs::create_directories(folder);
    const std::string task = c["scene"].get<std::string>() + ":" + c["task"].get<std::string>();
    const std::string seeds = std::to_string(c["seed"].get<std::uint64_t>()) + "-" + std::to_string(c["seed"].get<std::uint64_t>());
    std::vector<std::string> argv = {options.station.string(), "eval", "--out", run.root.string(), "--suite", task,
                                     "--seeds", seeds, "--conditioning", c["conditioning"], "--workers", "1",
                                     "--video", options.video, "--recordings", options.store.string(), "--run-id", id};
    // A first, then B: the plan runs checkpoints before remote policies, so the order is read
    // back from the plan rather than assumed
    EvalRequest request;
    request.run_id = id;
    request.suite = {task};
    request.conditionings = {c["conditioning"]};
    request.first_seed = c["seed"];
    request.seeds = 1;
    for (const char* label : {"A", "B"}) {
      const json& p = c["hidden_policies"][label];
      if (p.value("checkpoint", "").empty()) {
        argv.insert(argv.end(), {"--remote-policy", p["remote"]});
        request.remote_policies.push_back(p["remote"]);
      } else {
        argv.insert(argv.end(), {"--policy", p["checkpoint"]});
        request.checkpoints.emplace_back(p["checkpoint"].get<std::string>());
      }
    }
    if (c["conditioning"] == "language") {
      write_file_atomically(folder / "instructions.tsv", task + "\t" + c["instruction"].get<std::string>() + "\n");
      argv.insert(argv.end(), {"--instructions", (folder / "instructions.tsv").string()});
      request.instructions = (folder / "instructions.tsv").string();
    }
    try {
      const EvalPlan plan = make_plan(request);
      const pid_t pid = spawn_group(argv, folder / "arena.log", {}, kArenaNiceness);
      int status = 0;
      for (;;) {
        if (::waitpid(pid, &status, WNOHANG) == pid) break;
        {
          std::lock_guard lock(mutex);
          if (stopping) {
            stop_group(pid);
            return;  // marked failed when the arena opens again
          }
        }
        std::this_thread::sleep_for(std::chrono::milliseconds(200));
      }
      if (options.on_recorded) options.on_recorded();
      if (!WIFEXITED(status) || WEXITSTATUS(status) != 0) {
        throw std::runtime_error("the episodes did not run: " + tail_of_file(folder / "arena.log", 4));
      }
      const std::map<int, EpisodeRow> rows = read_rows(run);
      for (const PlannedEpisode& e : plan.episodes) {
        const EvalArm& arm = plan.arms[e.arm];
        const std::string arm_id = arm.remote ? arm.remote->name : arm.info.id;
        const auto row = rows.find(e.index);
        if (row == rows.end()) throw std::runtime_error("episode " + std::to_string(e.index) + " has no result");
        for (const char* label : {"A", "B"}) {
          if (c["assignment"][label] != arm_id || c["episodes"].contains(label)) continue;
          c["episodes"][label] = row->second.episode_id;
          c["automatic"][label] = {{"success", row->second.success}, {"partial", row->second.partial},
                                   {"steps", row->second.steps}, {"error", row->second.error}};
          break;
        }
      }
      if (!c["episodes"].contains("A") || !c["episodes"].contains("B")) {
        throw std::runtime_error("the run's episodes do not match the two policies");
      }
      c["state"] = "ready";
    } catch (const std::exception& e) {
      c["state"] = "failed";
      c["error"] = e.what();
    }
    save(c);
  }

  void loop() {
    for (;;) {
      json c;
      {
        std::unique_lock lock(mutex);
        wake.wait(lock, [&] { return stopping || pending; });
        if (stopping) return;
        c = std::move(*pending);
        pending.reset();
        running = true;
      }
      run(std::move(c));
      std::lock_guard lock(mutex);
      running = false;
    }
  }
};

Arena::Arena(ArenaOptions options) : impl_(std::make_unique<Impl>(std::move(options))) {
  impl_->thread = std::thread([this] { impl_->loop(); });
}

Arena::~Arena() {
  {
    std::lock_guard lock(impl_->mutex);
    impl_->stopping = true;
  }
  impl_->wake.notify_all();
  impl_->thread.join();
}

json Arena::shown(const json& comparison) {
  json out = comparison;
  out.erase("hidden_policies");
  if (out.value("state", "") != "judged") {
    out.erase("assignment");
    out.erase("episodes");
  }
  return out;
}

std::optional<std::string> Arena::episode_of(const std::string& id, const std::string& label) const {
  const std::optional<json> c = impl_->records.get(id);
  if (!c || !c->contains("episodes") || !(*c)["episodes"].contains(label)) return std::nullopt;
  return (*c)["episodes"][label].get<std::string>();
}

json Arena::start(const json& request, const std::vector<StationPolicy>& policies) {
  refuse_unknown_fields(request, {"scene", "task", "conditioning", "instruction", "seed", "evaluator"}, "a comparison");
  const std::string scene = string_field(request, "scene", "", kMaxNameBytes);
  const std::string task = string_field(request, "task", "", kMaxNameBytes);
  if (scene.empty() || task.empty()) throw std::invalid_argument("'scene' and 'task': which task to compare on");
  const SuiteTask suite_task = resolve_suite({scene + ":" + task}).front();
  const std::string conditioning = string_field(request, "conditioning", "language", 16);
  if (conditioning != "language" && conditioning != "goal") {
    throw std::invalid_argument("'conditioning': expected language or goal, got '" + conditioning + "'");
  }
  std::string instruction = string_field(request, "instruction", "", kMaxInstructionBytes);
  if (instruction.find_first_of("\t\r\n") != std::string::npos) {
    throw std::invalid_argument("'instruction': one line without tabs");
  }
  if (instruction.empty()) instruction = suite_task.instruction;
  const std::string evaluator = string_field(request, "evaluator", "", kMaxNameBytes);

  std::vector<const StationPolicy*> candidates;
  for (const StationPolicy& p : policies) {
    if (takes(p, scene, conditioning)) candidates.push_back(&p);
  }
  if (candidates.size() < 2) {
    throw std::invalid_argument("scene '" + scene + "' has " + std::to_string(candidates.size()) +
                                (candidates.size() == 1 ? " policy that takes " : " policies that take ") +
                                conditioning + " conditioning; a comparison needs two");
  }
  std::lock_guard lock(impl_->mutex);
  if (impl_->running || impl_->pending) throw std::invalid_argument("a comparison is running: wait for its episodes to end");
  std::uint64_t seed = 0;
  if (const auto it = request.find("seed"); it != request.end() && !it->is_null()) {
    if (!it->is_number_unsigned()) throw std::invalid_argument("'seed' must be a whole number from 0");
    seed = it->get<std::uint64_t>();
  } else {
    seed = kFirstArenaSeed + impl_->random() % kArenaSeeds;
  }
  // the pair with the fewest comparisons so far, ties broken at random; then A and B at random
  std::map<std::string, int> counts;
  for (const json& c : impl_->records.all()) {
    if (!c.contains("assignment")) continue;
    for (const char* label : {"A", "B"}) ++counts[c["assignment"][label].get<std::string>()];
  }
  std::vector<std::pair<const StationPolicy*, const StationPolicy*>> best;
  int fewest = std::numeric_limits<int>::max();
  for (std::size_t i = 0; i < candidates.size(); ++i) {
    for (std::size_t j = i + 1; j < candidates.size(); ++j) {
      const int n = counts[candidates[i]->id] + counts[candidates[j]->id];
      if (n < fewest) best.clear(), fewest = n;
      if (n == fewest) best.emplace_back(candidates[i], candidates[j]);
    }
  }
  auto [a, b] = best[impl_->random() % best.size()];
  if (impl_->random() % 2) std::swap(a, b);
  const auto policy_json = [](const StationPolicy* p) {
    return json{{"id", p->id}, {"checkpoint", p->checkpoint.empty() ? "" : fs::absolute(p->checkpoint).string()},
                {"remote", p->remote}};
  };
  json c = {{"id", impl_->records.next_id("cmp-")},
            {"state", "running"},
            {"scene", scene},
            {"task", task},
            {"conditioning", conditioning},
            {"instruction", conditioning == "language" ? instruction : ""},
            {"seed", seed},
            {"evaluator", evaluator},
            {"created_at", now_utc()},
            {"episodes", json::object()},
            {"automatic", json::object()},
            {"assignment", {{"A", a->id}, {"B", b->id}}},
            {"hidden_policies", {{"A", policy_json(a)}, {"B", policy_json(b)}}},
            {"error", ""}};
  impl_->records.put(c);
  impl_->pending = c;
  impl_->wake.notify_all();
  if (impl_->options.on_change) impl_->options.on_change(shown(c));
  return shown(c);
}

std::optional<json> Arena::judge(const std::string& id, const json& verdict) {
  refuse_unknown_fields(verdict, {"score_a", "score_b", "preference", "note", "evaluator"}, "a verdict");
  json v;
  for (const char* score : {"score_a", "score_b"}) {
    const auto it = verdict.find(score);
    if (it == verdict.end() || !it->is_number_integer() || it->get<long long>() < 0 || it->get<long long>() > 100) {
      throw std::invalid_argument(std::string("'") + score + "': a whole number from 0 to 100");
    }
    v[score] = it->get<int>();
  }
  const std::string preference = string_field(verdict, "preference", "", 8);
  if (preference != "A" && preference != "B" && preference != "tie") {
    throw std::invalid_argument("'preference': A, B or tie, got '" + preference + "'");
  }
  v["preference"] = preference;
  v["note"] = string_field(verdict, "note", "", kMaxNoteBytes);
  v["evaluator"] = string_field(verdict, "evaluator", "", kMaxNameBytes);
  v["judged_at"] = now_utc();
  std::lock_guard lock(impl_->mutex);
  std::optional<json> c = impl_->records.get(id);
  if (!c) return std::nullopt;
  if (c->value("state", "") != "ready") {
    throw std::invalid_argument("comparison " + id + " is " + c->value("state", "") + ", not ready to judge");
  }
  (*c)["verdict"] = v;
  (*c)["state"] = "judged";
  impl_->save(*c);
  return shown(*c);
}

std::vector<json> Arena::list() const {
  std::vector<json> out;
  for (const json& c : impl_->records.all()) out.push_back(shown(c));
  std::reverse(out.begin(), out.end());
  return out;
}

std::optional<json> Arena::find(const std::string& id) const {
  std::optional<json> c = impl_->records.get(id);
  if (c) c = shown(*c);
  return c;
}

json Arena::leaderboard(const std::string& scene) const { return arena_leaderboard(impl_->records.all(), scene); }

json arena_leaderboard(const std::vector<json>& comparisons, const std::string& scene) {
  std::vector<std::string> scenes;
  for (const json& c : comparisons) {
    const std::string s = c.value("scene", "");
    if (c.value("state", "") == "judged" && (scene.empty() || s == scene) &&
        std::find(scenes.begin(), scenes.end(), s) == scenes.end()) {
      scenes.push_back(s);
    }
  }
  std::sort(scenes.begin(), scenes.end());
  json out = {{"scenes", json::object()}, {"overall", board_of(judged_of(comparisons, scene))}};
  for (const std::string& s : scenes) out["scenes"][s] = board_of(judged_of(comparisons, s));
  out["method"] = "Bradley-Terry with ties (Davidson), a N(0, 4) prior on each log-strength; 95% intervals";
  return out;
}

std::string leaderboard_markdown(const json& leaderboard) {
  std::ostringstream out;
  out << std::fixed;
  const auto table = [&](const std::string& title, const json& board) {
    out << "## " << title << " (" << board.value("comparisons", 0) << " comparisons)\n\n"
        << "| policy | strength | 95% interval | comparisons | W-L-T | automatic success | mean human score |\n"
        << "|---|---|---|---|---|---|---|\n";
    for (const json& r : board["policies"]) {
      out << "| " << r["policy"].get<std::string>() << " | " << std::setprecision(2) << r["strength"].get<double>()
          << " ± " << r["standard_error"].get<double>() << " | [" << r["interval"][0].get<double>() << ", "
          << r["interval"][1].get<double>() << "] | " << r["comparisons"].get<int>() << " | " << r["wins"].get<int>()
          << "-" << r["losses"].get<int>() << "-" << r["ties"].get<int>() << " | " << std::setprecision(0)
          << 100 * r["automatic_success_rate"].get<double>() << "% of " << r["episodes"].get<int>() << " | "
          << std::setprecision(1) << r["mean_human_score"].get<double>() << " |\n";
    }
    out << "\n";
  };
  out << "# Arena leaderboard\n\n" << leaderboard.value("method", "") << ".\n\n";
  for (const auto& [scene, board] : leaderboard["scenes"].items()) table("scene " + scene, board);
  table("overall", leaderboard["overall"]);
  return out.str();
}

}  // namespace tra::station::eval
