#include "eval/jobs.h"

#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <condition_variable>
#include <fstream>
#include <map>
#include <mutex>
#include <regex>
#include <stdexcept>
#include <thread>

#include "eval/child_process.h"
#include "eval/plan.h"
#include "eval/runner.h"
#include "policies/remote_policy.h"
#include "sim/episodes/episode_file.h"
#include "store/records.h"

namespace tra::station::eval {
namespace {

namespace fs = std::filesystem;
using nlohmann::json;
using Clock = std::chrono::steady_clock;

constexpr auto kPollInterval = std::chrono::milliseconds(250);
constexpr std::size_t kMaxInstructionLines = 1000;
// a job's processes yield the CPU to the live session's threads
constexpr int kJobNiceness = 10;

std::string now_utc() { return sim::format_utc_timestamp(std::chrono::system_clock::now()); }

bool is_ended(const std::string& state) {
  return state == "completed" || state == "failed" || state == "cancelled";
}

std::string text_field(const json& request, const char* name, const std::string& fallback) {
  const auto it = request.find(name);
  if (it == request.end() || it->is_null()) return fallback;
  if (!it->is_string()) throw std::invalid_argument(std::string("'") + name + "' must be a string");
  return it->get<std::string>();
}

std::vector<std::string> split_commas(const std::string& text) {
  std::vector<std::string> out;
  std::string item;
  for (const char c : text + ",") {
    if (c != ',') {
      item += c;
    } else if (!item.empty()) {
      out.push_back(item);
      item.clear();
    }
  }
  return out;
}

// the instructions file of a job that lists its own sentences: one "TASK<tab>SENTENCE" a line
std::string instructions_tsv(const json& lines) {
  if (lines.size() > kMaxInstructionLines) {
    throw std::invalid_argument("'instructions': at most " + std::to_string(kMaxInstructionLines) + " lines");
  }
  std::string tsv;
  for (const json& line : lines) {
    if (!line.is_object() || !line.contains("task") || !line.contains("instruction") ||
        !line["task"].is_string() || !line["instruction"].is_string()) {
      throw std::invalid_argument("'instructions': each line must be {\"task\": ..., \"instruction\": ...}");
    }
    const std::string task = line["task"], sentence = line["instruction"];
    for (const std::string& text : {task, sentence}) {
      if (text.empty() || text.find_first_of("\t\n\r") != std::string::npos || text.size() > 500) {
        throw std::invalid_argument("'instructions': a task or sentence must be 1 to 500 characters "
                                    "without tabs or line breaks");
      }
    }
    tsv += task + "\t" + sentence + "\n";
  }
  return tsv;
}

}  // namespace

struct JobQueue::Impl {
  JobQueueOptions options;
  RecordStore records;
  mutable std::mutex mutex;
  std::condition_variable wake;
  bool stopping = false;
  std::string running;          // the id of the job the thread runs
  bool cancel_running = false;  // set by cancel() for it
  std::thread thread;

  explicit Impl(JobQueueOptions o) : options(std::move(o)), records(options.store, "jobs") {
    if (options.station.empty()) options.station = fs::read_symlink("/proc/self/exe");
  }

  fs::path run_folder(const std::string& id) const { return records.folder() / id; }

  void save(json& job) {
    records.put(job);
    if (options.on_change) options.on_change(job);
  }

  // the next job to run: one that was evaluating when the station stopped, else the oldest queued
  std::optional<json> next_job() const {
    std::optional<json> queued;
    for (const json& job : records.all()) {
      const std::string state = job.value("state", "");
      if (state == "evaluating") return job;
      if (state == "queued" && !queued) queued = job;
    }
    return queued;
  }

  // `station eval`'s flags for the job (its first attempt; later ones --resume)
  std::vector<std::string> eval_flags(const json& job) const {
    const json& r = job.at("request");
    const fs::path folder = run_folder(job.at("id"));
    std::vector<std::string> flags = {"--suite", r.at("suite"), "--seeds", r.at("seeds"),
                                      "--conditioning", r.at("conditioning"), "--physics", r.at("physics"),
                                      "--recordings", options.store.string(), "--run-id", job.at("run_id")};
    for (const json& p : job.at("checkpoints")) flags.insert(flags.end(), {"--policy", p.get<std::string>()});
    for (const json& p : job.at("remote_policies")) flags.insert(flags.end(), {"--remote-policy", p.get<std::string>()});
    const json& instructions = r.at("instructions");
    flags.insert(flags.end(), {"--instructions", instructions.is_string() ? instructions.get<std::string>()
                                                                        : (folder / "instructions.tsv").string()});
    return flags;
  }

  // every row the job's run (or its shards) has written
  std::map<int, EpisodeRow> rows_of(const json& job) const {
    const fs::path folder = run_folder(job.at("id"));
    if (job.value("where", "local") == "local") return read_rows(RunFolder(folder / "run"));
    std::map<int, EpisodeRow> rows;
    for (int shard = 0; shard < options.shards; ++shard) {
      const fs::path dir = folder / "run" / ("shard-" + std::to_string(shard));
      if (fs::exists(dir / "results")) rows.merge(read_rows(RunFolder(dir)));
    }
    return rows;
  }

  // reads the job's rows; saves and announces when they changed
  void update_progress(json& job, int done_at_start, Clock::time_point started) {
    std::map<int, EpisodeRow> rows;
    try {
      rows = rows_of(job);
    } catch (const std::exception&) {
      return;  // a file being written; the next poll reads it
    }
    const int done = static_cast<int>(rows.size());
    const int successes = static_cast<int>(
        std::count_if(rows.begin(), rows.end(), [](const auto& row) { return row.second.success; }));
    if (done == job.value("done", -1) && successes == job.value("successes", -1)) return;
    job["done"] = done;
    job["successes"] = successes;
    const int new_rows = done - done_at_start;
    if (new_rows > 0) {
      const double elapsed = std::chrono::duration<double>(Clock::now() - started).count();
      job["eta_s"] = elapsed / new_rows * std::max(0, job.value("episodes", 0) - done);
    }
    save(job);
  }

  // the job's process (or Slurm's) has ended: what came of it
  void finish(json& job, const std::string& state, const std::string& error) {
    job["state"] = state;
    job["ended_at"] = now_utc();
    job["error"] = error;
    job["eta_s"] = nullptr;
    if (options.on_recorded) options.on_recorded();
    save(job);
  }

  // true when the thread should stop waiting on the job's process (a cancel or a shutdown)
  bool interrupted(const std::string& id, bool& cancelled) {
    std::lock_guard lock(mutex);
    cancelled = cancel_running && running == id;
    return cancelled || stopping;
  }

  void run_local(json& job) {
    const std::string id = job.at("id");
    const fs::path folder = run_folder(id);
    const RunFolder run(folder / "run");
    std::vector<std::string> argv = {options.station.string(), "eval", "--out", run.root.string(),
                                     "--workers", std::to_string(options.workers), "--video", options.video};
    if (fs::exists(run.request())) {
      argv.push_back("--resume");
    } else {
      const std::vector<std::string> flags = eval_flags(job);
      argv.insert(argv.end(), flags.begin(), flags.end());
    }
    const pid_t pid = spawn_group(argv, folder / "job.log", {}, kJobNiceness);
    const auto started = Clock::now();
    const int done_at_start = job.value("done", 0);
    for (;;) {
      std::this_thread::sleep_for(kPollInterval);
      int status = 0;
      const bool exited = ::waitpid(pid, &status, WNOHANG) == pid;
      update_progress(job, done_at_start, started);
      if (exited) {
        ::kill(-pid, SIGKILL);
        if (WIFEXITED(status) && WEXITSTATUS(status) == 0) {
          finish(job, "completed", "");
        } else {
          finish(job, "failed", tail_of_file(folder / "job.log", 6));
        }
        return;
      }
      bool cancelled = false;
      if (interrupted(id, cancelled)) {
        stop_group(pid);
        update_progress(job, done_at_start, started);
        if (cancelled) {
          finish(job, "cancelled", "");
        } else {
          save(job);  // still "evaluating": the next queue resumes it
        }
        return;
      }
    }
  }

  // Slurm: submit-eval.sh's array and merge, then their progress until both have left the queue
  void run_slurm(json& job) {
    const std::string id = job.at("id");
    const fs::path folder = run_folder(id);
    const fs::path out = folder / "run";
    if (!job.contains("slurm_jobs")) {
      std::vector<std::string> argv = {(options.slurm / "submit-eval.sh").string(), std::to_string(options.shards),
                                       out.string(), "--video", options.video};
      const std::vector<std::string> flags = eval_flags(job);
      argv.insert(argv.end(), flags.begin(), flags.end());
      const fs::path log = folder / "job.log";
      const pid_t pid = spawn_group(argv, log, {"STATION=" + options.station.string(), "RUN_ID=" + job.at("run_id").get<std::string>()});
      int status = 0;
      ::waitpid(pid, &status, 0);
      std::smatch match;
      const std::string printed = tail_of_file(log, 3);
      static const std::regex submitted(R"(array ([0-9]+) merge ([0-9]+))");
      if (!WIFEXITED(status) || WEXITSTATUS(status) != 0 || !std::regex_search(printed, match, submitted)) {
        finish(job, "failed", "Slurm did not take the job: " + printed);
        return;
      }
      job["slurm_jobs"] = {match[1].str(), match[2].str()};
      save(job);
    }
    const std::string slurm_jobs = job["slurm_jobs"][0].get<std::string>() + "," + job["slurm_jobs"][1].get<std::string>();
    const auto started = Clock::now();
    const int done_at_start = job.value("done", 0);
    for (;;) {
      std::this_thread::sleep_for(kPollInterval * 4);
      update_progress(job, done_at_start, started);
      const fs::path probe = folder / "squeue.txt";
      const pid_t pid = spawn_group({"/bin/sh", "-c", "squeue -h -o %i -j " + slurm_jobs + " 2>&1"}, probe);
      int status = 0;
      ::waitpid(pid, &status, 0);
      const std::string queued = tail_of_file(probe, 50);
      fs::remove(probe);
      bool cancelled = false;
      if (interrupted(id, cancelled)) {
        if (cancelled) {
          const pid_t cancel = spawn_group({"/bin/sh", "-c", "scancel " + slurm_jobs}, folder / "job.log");
          ::waitpid(cancel, &status, 0);
          finish(job, "cancelled", "");
        }
        return;  // a shutdown leaves Slurm running: the next queue watches it again
      }
      // squeue names a finished job it has forgotten as an invalid id
      const bool in_queue = WIFEXITED(status) && WEXITSTATUS(status) == 0 && !queued.empty();
      if (in_queue) continue;
      const fs::path merged = out / "merged" / "table.json";
      if (!fs::exists(merged)) {
        finish(job, "failed", "the Slurm jobs " + slurm_jobs + " ended without a merged table; " +
                                  tail_of_file(out / "slurm" / "merge.log", 3));
        return;
      }
      // the merged table, where the Episodes page's suite view reads a run's table
      std::ifstream in(merged);
      const json table = json::parse(in, nullptr, false);
      const fs::path kept = suite_table_path(options.store, job.at("run_id"));
      fs::create_directories(kept.parent_path());
      write_file_atomically(kept, table.dump() + "\n");
      std::error_code ignored;
      fs::copy_file(out / "merged" / "chart.svg", fs::path(kept).replace_extension(".svg"),
                    fs::copy_options::overwrite_existing, ignored);
      finish(job, "completed", "");
      return;
    }
  }

  void run(json job) {
    job["state"] = "evaluating";
    if (job.value("started_at", "").empty()) job["started_at"] = now_utc();
    job["attempts"] = job.value("attempts", 0) + 1;
    job["error"] = "";
    save(job);
    try {
      if (job.value("where", "local") == "slurm") {
        run_slurm(job);
      } else {
        run_local(job);
      }
    } catch (const std::exception& e) {
      finish(job, "failed", e.what());
    }
    std::lock_guard lock(mutex);
    running.clear();
  }

  void loop() {
    for (;;) {
      std::optional<json> job;
      {
        std::unique_lock lock(mutex);
        if (stopping) return;
        job = next_job();  // under the lock, so that cancel() sees it running or not at all
        if (!job) {
          wake.wait_for(lock, std::chrono::seconds(1));
          continue;
        }
        running = job->at("id");
        cancel_running = false;
      }
      run(std::move(*job));
    }
  }
};

JobQueue::JobQueue(JobQueueOptions options) : impl_(std::make_unique<Impl>(std::move(options))) {
  impl_->thread = std::thread([this] { impl_->loop(); });
}

JobQueue::~JobQueue() {
  {
    std::lock_guard lock(impl_->mutex);
    impl_->stopping = true;
  }
  impl_->wake.notify_all();
  impl_->thread.join();
}

json JobQueue::submit(const json& request, const std::vector<StationPolicy>& known, const std::string& submitted_by) {
  if (!request.is_object()) throw std::invalid_argument("a job must be a JSON object");
  for (const auto& [key, value] : request.items()) {
    static const std::vector<std::string> fields = {"suite", "policies", "remote_policies", "seeds", "conditioning",
                                                    "instructions", "physics"};
    if (std::find(fields.begin(), fields.end(), key) == fields.end()) {
      throw std::invalid_argument("unknown field '" + key + "' (a job has suite, policies, remote_policies, seeds, "
                                  "conditioning, instructions, physics)");
    }
  }
  json normal = {{"suite", text_field(request, "suite", "")},
                 {"seeds", text_field(request, "seeds", "1000-1019")},
                 {"conditioning", text_field(request, "conditioning", "both")},
                 {"physics", text_field(request, "physics", "mujoco")},
                 {"policies", json::array()}};
  if (normal["suite"] == "") throw std::invalid_argument("'suite': name a suite or tasks as SCENE:TASK,...");
  EvalRequest eval;
  eval.suite = split_commas(normal["suite"]);
  std::tie(eval.first_seed, eval.seeds) = parse_seeds(normal["seeds"], "'seeds'");
  const std::string conditioning = normal["conditioning"];
  if (conditioning != "language" && conditioning != "goal" && conditioning != "both") {
    throw std::invalid_argument("'conditioning': expected language, goal or both, got '" + conditioning + "'");
  }
  eval.conditionings = conditioning == "both" ? std::vector<std::string>{"language", "goal"}
                                              : std::vector<std::string>{conditioning};
  eval.physics = sim::parse_physics(normal["physics"]);
  json checkpoints = json::array(), remotes = json::array();
  // remote policies named by their spec, as the Evaluate page adds them after a connection test
  normal["remote_policies"] = json::array();
  if (const auto specs = request.find("remote_policies"); specs != request.end() && !specs->is_null()) {
    if (!specs->is_array()) throw std::invalid_argument("'remote_policies': a list of remote-policy specs");
    for (const json& spec : *specs) {
      if (!spec.is_string()) throw std::invalid_argument("'remote_policies': a list of remote-policy specs");
      try {
        parse_remote_policy(spec);
      } catch (const std::invalid_argument& e) {
        throw std::invalid_argument(std::string("'remote_policies': ") + e.what());
      }
      normal["remote_policies"].push_back(spec);
      remotes.push_back(spec);
      eval.remote_policies.push_back(spec);
    }
  }
  const auto policies = request.find("policies");
  const bool no_policies = policies == request.end() || policies->is_null() || (policies->is_array() && policies->empty());
  if (no_policies && normal["remote_policies"].empty()) {
    throw std::invalid_argument("'policies': a list of the station's policy ids (or 'remote_policies': specs)");
  }
  if (!no_policies && !policies->is_array()) throw std::invalid_argument("'policies': a list of the station's policy ids");
  for (const json& p : no_policies ? json::array() : *policies) {
    if (!p.is_string()) throw std::invalid_argument("'policies': a list of the station's policy ids");
    const auto it = std::find_if(known.begin(), known.end(), [&](const StationPolicy& k) { return k.id == p; });
    if (it == known.end()) {
      std::string ids;
      for (const StationPolicy& k : known) ids += (ids.empty() ? "" : ", ") + k.id;
      throw std::invalid_argument("'policies': no policy '" + p.get<std::string>() + "' (the station has: " +
                                  (ids.empty() ? "none" : ids) + ")");
    }
    normal["policies"].push_back(p);
    if (!it->checkpoint.empty()) {
      checkpoints.push_back(fs::absolute(it->checkpoint).string());
      eval.checkpoints.push_back(fs::absolute(it->checkpoint));
    } else {
      remotes.push_back(it->remote);
      eval.remote_policies.push_back(it->remote);
    }
  }
  std::string tsv;
  const auto instructions = request.find("instructions");
  if (instructions == request.end() || instructions->is_null()) {
    normal["instructions"] = "task";
  } else if (instructions->is_string() && (*instructions == "task" || *instructions == "paraphrases")) {
    normal["instructions"] = *instructions;
    eval.instructions = instructions->get<std::string>();
  } else if (instructions->is_array()) {
    tsv = instructions_tsv(*instructions);
    normal["instructions"] = *instructions;
  } else {
    throw std::invalid_argument("'instructions': \"task\", \"paraphrases\" or a list of {task, instruction}");
  }

  std::lock_guard lock(impl_->mutex);
  const std::string id = impl_->records.next_id("job-");
  const fs::path folder = impl_->run_folder(id);
  fs::create_directories(folder);
  if (!tsv.empty()) {
    write_file_atomically(folder / "instructions.tsv", tsv);
    eval.instructions = (folder / "instructions.tsv").string();
  }
  // what `station eval` would refuse, refused now, and the episodes it will run
  int episodes = 0;
  try {
    eval.run_id = id;
    episodes = static_cast<int>(make_plan(eval).episodes.size());
  } catch (...) {
    std::error_code ignored;
    fs::remove_all(folder, ignored);
    throw;
  }
  json job = {{"id", id},
              {"state", "queued"},
              {"request", normal},
              {"checkpoints", checkpoints},
              {"remote_policies", remotes},
              {"submitted_by", submitted_by},
              {"submitted_at", now_utc()},
              {"started_at", ""},
              {"ended_at", ""},
              {"episodes", episodes},
              {"done", 0},
              {"successes", 0},
              {"eta_s", nullptr},
              {"attempts", 0},
              {"error", ""},
              {"run_id", id},
              {"where", impl_->options.slurm.empty() ? "local" : "slurm"}};
  impl_->records.put(job);
  if (impl_->options.on_change) impl_->options.on_change(job);
  impl_->wake.notify_all();
  return job;
}

std::vector<json> JobQueue::list() const {
  std::vector<json> jobs = impl_->records.all();
  std::reverse(jobs.begin(), jobs.end());
  return jobs;
}

std::optional<json> JobQueue::find(const std::string& id) const { return impl_->records.get(id); }

std::optional<json> JobQueue::cancel(const std::string& id) {
  std::unique_lock lock(impl_->mutex);
  std::optional<json> job = impl_->records.get(id);
  if (!job) return std::nullopt;
  const std::string state = job->value("state", "");
  if (is_ended(state)) throw std::invalid_argument("job " + id + " has ended (" + state + "): nothing to cancel");
  if (impl_->running == id) {
    impl_->cancel_running = true;
    // the thread stops its processes and saves the record; wait for it, briefly
    for (int i = 0; i < 100 && impl_->running == id; ++i) {
      lock.unlock();
      std::this_thread::sleep_for(std::chrono::milliseconds(50));
      lock.lock();
    }
    return impl_->records.get(id);
  }
  (*job)["state"] = "cancelled";
  (*job)["ended_at"] = now_utc();
  impl_->save(*job);
  return job;
}

std::optional<json> JobQueue::retry(const std::string& id) {
  std::lock_guard lock(impl_->mutex);
  std::optional<json> job = impl_->records.get(id);
  if (!job) return std::nullopt;
  const std::string state = job->value("state", "");
  if (state != "failed" && state != "cancelled") {
    throw std::invalid_argument("job " + id + " is " + state + ": only a failed or cancelled job is retried");
  }
  if (job->value("where", "local") == "slurm" && job->contains("slurm_jobs")) {
    // Slurm's shards cannot resume: the job runs again, its earlier attempt kept aside
    const fs::path run = impl_->run_folder(id) / "run";
    std::error_code ignored;
    fs::rename(run, fs::path(run.string() + "-attempt" + std::to_string(job->value("attempts", 0))), ignored);
    (*job)["done"] = 0;
    (*job)["successes"] = 0;
  }
  (*job)["state"] = "queued";
  (*job)["ended_at"] = "";
  (*job)["error"] = "";
  job->erase("slurm_jobs");
  impl_->save(*job);
  impl_->wake.notify_all();
  return job;
}

}  // namespace tra::station::eval
