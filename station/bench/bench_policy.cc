#include "bench/bench_policy.h"

#include <poll.h>
#include <spawn.h>
#include <sys/resource.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <map>
#include <thread>
#include <vector>

#include "policy/bench.h"
#include "policy/observation.h"
#include "policy/vocabulary.h"
#include "sim/scene/scene.h"
#include "sim/tasks/task.h"

extern char** environ;

namespace tra::station {
namespace {

namespace fs = std::filesystem;

double median(std::vector<double> v) {
  if (v.empty()) return 0.0;
  std::sort(v.begin(), v.end());
  return v[v.size() / 2];
}

struct ProcessResult {
  int exit_code = -1;  // the child's exit status; -1 when it did not start or was signalled
  std::string out, err;
};

// runs argv[0] (a path, no PATH search) with argv, stdout and stderr captured
ProcessResult run_process(const std::vector<std::string>& argv) {
  ProcessResult r;
  int out[2], err[2];
  if (pipe(out) != 0) return r;
  if (pipe(err) != 0) {
    close(out[0]);
    close(out[1]);
    return r;
  }
  posix_spawn_file_actions_t actions;
  posix_spawn_file_actions_init(&actions);
  posix_spawn_file_actions_adddup2(&actions, out[1], STDOUT_FILENO);
  posix_spawn_file_actions_adddup2(&actions, err[1], STDERR_FILENO);
  for (const int fd : {out[0], out[1], err[0], err[1]})
    posix_spawn_file_actions_addclose(&actions, fd);
  std::vector<std::string> words = argv;
  std::vector<char*> pointers;
  for (std::string& w : words) pointers.push_back(w.data());
  pointers.push_back(nullptr);
  pid_t pid = 0;
  const int spawned = posix_spawn(&pid, pointers[0], &actions, nullptr, pointers.data(), environ);
  posix_spawn_file_actions_destroy(&actions);
  close(out[1]);
  close(err[1]);
  if (spawned != 0) {
    close(out[0]);
    close(err[0]);
    r.err = std::string("cannot start it: ") + std::strerror(spawned);
    return r;
  }
  pollfd fds[2] = {{out[0], POLLIN, 0}, {err[0], POLLIN, 0}};
  std::string* into[2] = {&r.out, &r.err};
  int open = 2;
  char buffer[4096];
  while (open > 0) {
    if (poll(fds, 2, -1) < 0) break;
    for (int i = 0; i < 2; ++i) {
      if (fds[i].fd < 0 || !(fds[i].revents & (POLLIN | POLLHUP | POLLERR))) continue;
      const ssize_t n = read(fds[i].fd, buffer, sizeof buffer);
      if (n > 0) {
        into[i]->append(buffer, static_cast<std::size_t>(n));
      } else {
        close(fds[i].fd);
        fds[i].fd = -1;
        --open;
      }
    }
  }
  int status = 0;
  waitpid(pid, &status, 0);
  r.exit_code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  return r;
}

// the last line with text of a process's output (the reference prints its JSON last)
std::string last_line(const std::string& text) {
  const std::size_t end = text.find_last_not_of("\n\r ");
  if (end == std::string::npos) return "";
  const std::size_t newline = text.rfind('\n', end);
  const std::size_t start = newline == std::string::npos ? 0 : newline + 1;
  return text.substr(start, end + 1 - start);
}

// one run of the reference script: its JSON, or the reason it gave none
struct ReferenceRun {
  nlohmann::json result;
  std::string unavailable;  // non-empty: why there is no result
};

ReferenceRun run_reference(const PolicyBenchOptions& o, const policy::TrainingBenchOptions& t,
                           const fs::path& loss_check) {
  ReferenceRun run;
  std::error_code error;
  if (access(o.python.c_str(), X_OK) != 0) {
    run.unavailable =
        "no interpreter '" + o.python.string() + "' (Debian's python3 with python3-torch)";
    return run;
  }
  if (!fs::is_regular_file(o.reference, error)) {
    run.unavailable = "reference script '" + o.reference.string() + "': no such file";
    return run;
  }
  std::vector<std::string> argv = {o.python.string(),
                                   o.reference.string(),
                                   "--config",
                                   nlohmann::json(t.config).dump(),
                                   "--observation-size",
                                   std::to_string(t.observation_size),
                                   "--vocabulary",
                                   std::to_string(t.vocabulary),
                                   "--instruction-length",
                                   std::to_string(t.instruction_length),
                                   "--tasks",
                                   std::to_string(t.tasks),
                                   "--warmup",
                                   std::to_string(t.warmup_steps),
                                   "--steps",
                                   std::to_string(t.steps),
                                   "--seed",
                                   std::to_string(t.seed)};
  if (!loss_check.empty()) {
    argv.push_back("--check");
    argv.push_back(loss_check.string());
  }
  const ProcessResult p = run_process(argv);
  nlohmann::json j;
  try {
    j = nlohmann::json::parse(last_line(p.out));
  } catch (const nlohmann::json::exception&) {
    j = nullptr;
  }
  if (j.is_object() && j.contains("unavailable")) {
    run.unavailable = j["unavailable"].get<std::string>();
  } else if (p.exit_code != 0 || !j.is_object() || !j.contains("samples_per_s")) {
    std::string tail = p.err.size() > 600 ? "..." + p.err.substr(p.err.size() - 600) : p.err;
    while (!tail.empty() && tail.back() == '\n') tail.pop_back();
    run.unavailable = o.python.string() + " " + o.reference.filename().string() + " exited " +
                      std::to_string(p.exit_code) + " without a result" +
                      (tail.empty() ? "" : ": " + tail);
  } else {
    run.result = std::move(j);
  }
  return run;
}

std::string shape_text(const std::vector<std::int64_t>& shape) {
  std::string s = "[";
  for (std::size_t i = 0; i < shape.size(); ++i) s += (i ? ", " : "") + std::to_string(shape[i]);
  return s + "]";
}

// the tensors whose name or shape differ between the two sides
std::vector<std::string> parameter_mismatches(
    const std::map<std::string, std::vector<std::int64_t>>& cpp, const nlohmann::json& python) {
  std::vector<std::string> out;
  std::map<std::string, std::vector<std::int64_t>> py;
  for (const auto& [name, shape] : python.items())
    py[name] = shape.get<std::vector<std::int64_t>>();
  for (const auto& [name, shape] : cpp) {
    const auto it = py.find(name);
    if (it == py.end()) {
      out.push_back(name + " " + shape_text(shape) + ": only in C++");
    } else if (it->second != shape) {
      out.push_back(name + ": C++ " + shape_text(shape) + ", Python " + shape_text(it->second));
    }
  }
  for (const auto& [name, shape] : py) {
    if (!cpp.count(name)) out.push_back(name + " " + shape_text(shape) + ": only in Python");
  }
  return out;
}

nlohmann::ordered_json round_summary(const std::vector<double>& samples_per_s,
                                     const std::vector<double>& step_ms, long long parameters) {
  // the fastest step is the one other processes disturbed least: on a shared machine it is the
  // steadier figure of the two
  return {
      {"samples_per_s", median(samples_per_s)},
      {"rounds_samples_per_s", samples_per_s},
      {"step_ms_median", median(step_ms)},
      {"step_ms_min", step_ms.empty() ? 0.0 : *std::min_element(step_ms.begin(), step_ms.end())},
      {"parameters", parameters}};
}

struct SceneFacts {
  int observation_size = 0;
  policy::Vocabulary vocabulary;
  int instruction_length = 2;
  int tasks = 1;
  std::string instruction;
};

// the vocabulary and instruction lengths of the scene's training tasks, as a dataset of them has
SceneFacts scene_facts(const std::string& scene_name) {
  const sim::Scene scene = sim::load_scene(scene_name);
  SceneFacts f;
  f.observation_size = policy::StateObservation(scene).size();
  std::vector<std::string> sentences;
  int tasks = 0;
  for (const sim::Task& task : sim::load_tasks(scene)) {
    if (task.set != "training") continue;
    ++tasks;
    if (f.instruction.empty()) f.instruction = task.instruction;
    sentences.push_back(task.instruction);
    sentences.insert(sentences.end(), task.paraphrases.begin(), task.paraphrases.end());
  }
  f.vocabulary = policy::Vocabulary::build(sentences);
  for (const auto& s : sentences) {
    f.instruction_length =
        std::max(f.instruction_length, static_cast<int>(f.vocabulary.encode(s).size()));
  }
  f.tasks = std::max(1, tasks);
  return f;
}

std::string load_average() {
  std::ifstream in("/proc/loadavg");
  std::string one, five, fifteen;
  in >> one >> five >> fifteen;
  return in ? one + " " + five + " " + fifteen : "unknown";
}

nlohmann::ordered_json latency_json(const policy::LatencyMs& l) {
  return {{"median", l.median}, {"p90", l.p90}};
}

// removes a scratch folder when it goes out of scope
struct ScratchFolder {
  fs::path path;
  explicit ScratchFolder(fs::path p) : path(std::move(p)) { fs::create_directories(path); }
  ~ScratchFolder() {
    std::error_code ignored;
    fs::remove_all(path, ignored);
  }
  ScratchFolder(const ScratchFolder&) = delete;
  ScratchFolder& operator=(const ScratchFolder&) = delete;
};

// the names and shapes of both sides' tensors; a problem line where they differ
void compare_parameters(const std::string& mode, const policy::TrainingBenchResult& cpp,
                        const nlohmann::json& python, nlohmann::ordered_json& entry,
                        std::vector<std::string>& problems) {
  const long long reference = python.value("parameters", -1LL);
  const std::vector<std::string> mismatches = parameter_mismatches(
      cpp.parameter_shapes, python.value("parameter_shapes", nlohmann::json::object()));
  const bool match = cpp.parameters == reference && mismatches.empty();
  entry["parameters_match"] = match;
  if (match) return;
  entry["parameter_mismatches"] = mismatches;
  problems.push_back(mode + ": PARAMETER MISMATCH: C++ " + std::to_string(cpp.parameters) +
                     " values, Python " + std::to_string(reference) +
                     (mismatches.empty() ? "" : "; first: " + mismatches.front()));
}

// the loss of the same weights on the same batch, computed by each side
void compare_loss(const std::string& mode, const std::map<std::string, double>& cpp,
                  const nlohmann::json& python, nlohmann::ordered_json& entry,
                  std::vector<std::string>& problems) {
  nlohmann::ordered_json check = {{"cpp", cpp}};
  const nlohmann::json reference = python.value("loss_check", nlohmann::json());
  if (!reference.is_object() || reference.contains("error")) {
    const std::string why = !reference.is_object() ? std::string("the reference computed none")
                            : reference["error"].is_string() ? reference["error"].get<std::string>()
                                                             : reference["error"].dump();
    check["python"] = "error: " + why;
    check["match"] = false;
    problems.push_back(mode + ": LOSS CHECK FAILED: " + why);
    entry["loss_check"] = check;
    return;
  }
  check["python"] = reference;
  double worst = 0.0;
  bool match = reference.size() == cpp.size();
  for (const auto& [term, value] : cpp) {
    if (!reference.contains(term) || !reference[term].is_number()) {
      match = false;
      continue;
    }
    const double diff = std::abs(value - reference[term].get<double>());
    worst = std::max(worst, diff);
    match = match && diff <= 1e-4 * std::max(1.0, std::abs(value));
  }
  check["max_abs_diff"] = worst;
  check["match"] = match;
  if (!match) {
    problems.push_back(mode + ": LOSS MISMATCH: the same weights and batch give C++ " +
                       nlohmann::json(cpp).dump() + ", Python " + reference.dump());
  }
  entry["loss_check"] = check;
}

// one mode's training rounds, C++ and Python in turn
nlohmann::ordered_json training_entry(const PolicyBenchOptions& o, const SceneFacts& facts,
                                      policy::ObservationMode mode, const fs::path& scratch,
                                      std::vector<std::string>& problems) {
  const std::string name = policy::to_string(mode);
  const bool pixels = mode == policy::ObservationMode::kPixels;
  policy::TrainingBenchOptions t;
  t.config.method = policy::Method::kTra;
  t.config.mode = mode;
  t.config.image_size = o.image_size;
  t.config.batch = o.batch;
  t.config.threads = o.threads;
  t.observation_size = pixels ? 7 : facts.observation_size;
  t.vocabulary = facts.vocabulary.size();
  t.instruction_length = facts.instruction_length;
  t.tasks = facts.tasks;
  t.warmup_steps = o.warmup_steps;
  t.steps = o.steps;

  const fs::path loss_file = scratch / (name + "-loss-check.pt");
  const std::map<std::string, double> cpp_loss = policy::write_loss_check(t, loss_file);
  std::vector<double> cpp_rate, py_rate, cpp_ms, py_ms;
  policy::TrainingBenchResult cpp;
  nlohmann::json python;  // the first Python run's JSON
  std::string unavailable;
  for (int round = 0; round < o.rounds; ++round) {
    t.seed = static_cast<std::uint64_t>(round);
    cpp = policy::bench_training(t);
    cpp_rate.push_back(cpp.samples_per_s);
    cpp_ms.insert(cpp_ms.end(), cpp.step_ms.begin(), cpp.step_ms.end());
    std::fprintf(stderr, "bench --policy: %s training round %d/%d: C++ %.0f samples/s",
                 name.c_str(), round + 1, o.rounds, cpp.samples_per_s);
    if (unavailable.empty()) {
      const ReferenceRun py = run_reference(o, t, round == 0 ? loss_file : fs::path());
      if (!py.unavailable.empty()) {
        unavailable = py.unavailable;
      } else {
        if (round == 0) python = py.result;
        py_rate.push_back(py.result["samples_per_s"].get<double>());
        for (const auto& ms : py.result.value("step_ms", nlohmann::json::array()))
          py_ms.push_back(ms.get<double>());
        std::fprintf(stderr, ", Python %.0f samples/s", py_rate.back());
      }
    }
    std::fprintf(stderr, "\n");
  }

  nlohmann::ordered_json entry = {{"method", "tra"},
                                  {"mode", name},
                                  {"batch", o.batch},
                                  {"threads", o.threads},
                                  {"observation_size", t.observation_size},
                                  {"vocabulary", t.vocabulary},
                                  {"instruction_length", t.instruction_length},
                                  {"latent", t.config.latent},
                                  {"hidden", t.config.hidden},
                                  {"warmup_steps", o.warmup_steps},
                                  {"steps_per_round", o.steps},
                                  {"rounds", o.rounds}};
  if (pixels) entry["image_size"] = o.image_size;
  entry["cpp"] = round_summary(cpp_rate, cpp_ms, cpp.parameters);
  if (!unavailable.empty()) {
    entry["python"] = "unavailable: " + unavailable;
    entry["ratio_cpp_over_python"] = nullptr;
    return entry;
  }
  nlohmann::ordered_json py = round_summary(py_rate, py_ms, python.value("parameters", -1LL));
  py["torch"] = python.value("torch", "");
  py["python"] = python.value("python", "");
  py["threads"] = python.value("threads", 0);
  entry["python"] = py;
  const double ratio = median(cpp_rate) / median(py_rate);
  entry["ratio_cpp_over_python"] = ratio;
  if (!py_ms.empty() && !cpp_ms.empty()) {
    entry["ratio_of_fastest_steps"] = *std::min_element(py_ms.begin(), py_ms.end()) /
                                      *std::min_element(cpp_ms.begin(), cpp_ms.end());
  }
  entry["target_ratio"] = 1.0;
  entry["meets_target"] = ratio >= 1.0;
  compare_parameters(name, cpp, python, entry, problems);
  compare_loss(name, cpp_loss, python, entry, problems);
  return entry;
}

// one mode's latency per control step, on o.threads and on one thread
nlohmann::ordered_json inference_entry(const PolicyBenchOptions& o, const SceneFacts& facts,
                                       policy::ObservationMode mode, const fs::path& scratch) {
  const std::string name = policy::to_string(mode);
  const bool pixels = mode == policy::ObservationMode::kPixels;
  constexpr int kFrameSize = 128;  // what the recorded over_shoulder frames have
  constexpr double kTargetMs = 20.0;
  nlohmann::ordered_json entry = {
      {"scene", o.scene}, {"method", "tra"}, {"conditioning", "language"}};
  if (pixels) {
    entry["frame_size"] = kFrameSize;
    entry["image_size"] = o.image_size;
  }
  // on one thread too where the bench runs on more: a policy acting alone may be faster on one
  std::vector<int> thread_counts = {o.threads};
  if (o.threads != 1) thread_counts.push_back(1);
  for (const int threads : thread_counts) {
    policy::InferenceBenchOptions i;
    i.config.method = policy::Method::kTra;
    i.config.mode = mode;
    i.config.image_size = o.image_size;
    i.scene = o.scene;
    i.words = facts.vocabulary.words();
    i.instruction = facts.instruction;
    i.frame_size = kFrameSize;
    i.threads = threads;
    i.steps = o.inference_steps;
    i.checkpoint = scratch / ("untrained-" + name + ".pt");
    const policy::InferenceBenchResult r = policy::bench_inference(i);
    nlohmann::ordered_json at = {{"act_ms", latency_json(r.act)},
                                 {"network_ms", latency_json(r.network)}};
    if (pixels) at["render_ms"] = latency_json(r.render);
    at["parameters"] = r.parameters;
    if (pixels && threads == o.threads) {
      at["target_ms"] = kTargetMs;
      at["meets_target"] = r.act.median < kTargetMs;
      at["p90_meets_target"] = r.act.p90 < kTargetMs;
    }
    std::fprintf(stderr, "bench --policy: %s inference on %d thread(s): act %.2f ms median\n",
                 name.c_str(), threads, r.act.median);
    entry["threads_" + std::to_string(threads)] = at;
  }
  return entry;
}

}  // namespace

fs::path default_policy_reference() {
#ifdef TRA_POLICY_REFERENCE
  return TRA_POLICY_REFERENCE;
#else
  return "policy/bench/reference_train.py";
#endif
}

nlohmann::ordered_json bench_policy(const PolicyBenchOptions& o) {
  const SceneFacts facts = scene_facts(o.scene);
  const ScratchFolder scratch(fs::temp_directory_path() /
                              ("tra-bench-policy-" + std::to_string(getpid())));
  auto env = [](const char* name) -> nlohmann::json {
    const char* v = std::getenv(name);
    return v ? nlohmann::json(v) : nlohmann::json(nullptr);
  };
  nlohmann::ordered_json report;
  // what decides how fast torch runs here besides the code: other load, OpenMP's waiting, malloc
  report["machine"] = {{"hardware_threads", std::thread::hardware_concurrency()},
                       {"load_average_before", load_average()},
                       {"OMP_NUM_THREADS", env("OMP_NUM_THREADS")},
                       {"OMP_WAIT_POLICY", env("OMP_WAIT_POLICY")},
                       {"GLIBC_TUNABLES", env("GLIBC_TUNABLES")},
                       {"nice", getpriority(PRIO_PROCESS, 0)}};
  report["reference"] = {{"python", o.python.string()}, {"script", o.reference.string()}};
  std::vector<std::string> problems;
  constexpr policy::ObservationMode kModes[] = {policy::ObservationMode::kState,
                                                policy::ObservationMode::kPixels};
  for (const auto mode : kModes) {
    report["training"][policy::to_string(mode)] =
        training_entry(o, facts, mode, scratch.path, problems);
  }
  if (o.inference_steps > 0) {
    for (const auto mode : kModes) {
      report["inference"][policy::to_string(mode)] = inference_entry(o, facts, mode, scratch.path);
    }
  }
  report["machine"]["load_average_after"] = load_average();
  report["problems"] = problems;
  for (const auto& p : problems) std::fprintf(stderr, "bench --policy: %s\n", p.c_str());
  return report;
}

}  // namespace tra::station
