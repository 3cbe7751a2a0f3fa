#pragma once

#include <filesystem>
#include <functional>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

namespace tra::station::eval {

/// How `station serve` runs evaluation jobs (docs/evaluation.md, "Jobs from the browser").
struct JobQueueOptions {
  /// The episode store: the jobs' records are `<store>/jobs/<id>.json` (store/records.h), each
  /// job's `station eval` run folder `<store>/jobs/<id>/`, and its episodes are recorded into the
  /// store itself, where the Episodes page lists them and its suite view shows the table.
  std::filesystem::path store;
  /// The `station` binary that runs `station eval` (this process's own by default).
  std::filesystem::path station;
  /// Worker processes of each job (`--eval-workers`).
  int workers = 1;
  /// `--eval-slurm DIR`: the Slurm scripts (station/slurm) to submit jobs with as `shards`
  /// array tasks and a merge; empty: jobs run here.
  std::filesystem::path slurm;
  int shards = 2;
  /// What each episode stores (runner.h's WorkerOptions::video).
  std::string video = "policy";
  /// Called on the queue's thread with a job's record after every change (state, progress).
  std::function<void(const nlohmann::json& job)> on_change;
  /// Called when a job's process has ended, so that the store's index picks its episodes up.
  std::function<void()> on_recorded;
};

/// A policy of the station that a job or an arena comparison may run: a loaded checkpoint's
/// file, or a remote policy's spec (policies/remote_policy.h).
struct StationPolicy {
  std::string id;
  std::filesystem::path checkpoint;
  std::string remote;
  /// The scene a checkpoint was trained on; "" for a remote policy, which runs every scene.
  std::string scene;
  /// What it can be conditioned on: "language", "goal" or both.
  std::vector<std::string> conditionings;
};

/// The evaluation queue of `station serve`: jobs run one at a time, each as a `station eval`
/// process (or, with `slurm`, a Slurm job array and its merge), beside the live session.
///
/// A job's record (store/records.h) is a JSON object: `id` ("job-000001"), `state` (queued ->
/// evaluating -> completed | failed | cancelled), `request` (as submitted), `submitted_by`,
/// `submitted_at`, `started_at`, `ended_at`, `episodes` (planned), `done`, `successes`,
/// `eta_s` (null until an episode of this attempt has ended), `attempts`, `error`, `run_id`
/// (its suite run, for the Episodes page's suite view), `where` ("local" or "slurm"), and
/// `slurm_jobs` while Slurm runs it.
///
/// The records are the queue: a job that was evaluating when the station stopped (even by
/// kill -9, whose eval processes die with it) is resumed first when a queue opens the store
/// again, with `station eval --resume`, so its done episodes are neither run nor counted twice.
/// Thread-safe.
class JobQueue final {
 public:
  /// Opens the store's jobs and starts the queue's thread. Throws std::runtime_error naming
  /// the store when it cannot be used.
  explicit JobQueue(JobQueueOptions options);
  /// Stops the running job's processes (it resumes when a queue opens the store again) and the
  /// thread.
  ~JobQueue();
  JobQueue(const JobQueue&) = delete;
  JobQueue& operator=(const JobQueue&) = delete;

  /// Checks a submission and queues it; returns its record. `request`: `suite` (a suite name or
  /// "SCENE:TASK,..."), `policies` (ids of `known`), `remote_policies` (specs of policies served
  /// elsewhere, parse_remote_policy's form; one of the two lists may be empty), `seeds` ("A-B", default "1000-1019"),
  /// `conditioning` ("language", "goal" or "both", the default), `instructions` ("task", the
  /// default, "paraphrases", or a list of {task, instruction}), `physics` ("mujoco" or
  /// "bullet"). Throws std::invalid_argument naming the field that is wrong, or what
  /// `station eval` would refuse (an unknown task, a policy of no scene of the suite, ...).
  nlohmann::json submit(const nlohmann::json& request, const std::vector<StationPolicy>& known,
                        const std::string& submitted_by);
  /// Every job, newest first.
  std::vector<nlohmann::json> list() const;
  std::optional<nlohmann::json> find(const std::string& id) const;
  /// Cancels a queued or evaluating job (its processes are stopped; the episodes it recorded
  /// stay); returns its record, nullopt for an unknown id. Throws std::invalid_argument for a
  /// job that has ended.
  std::optional<nlohmann::json> cancel(const std::string& id);
  /// Queues a failed or cancelled job again, to go on from the episodes it recorded; returns its
  /// record, nullopt for an unknown id. Throws std::invalid_argument for any other state.
  std::optional<nlohmann::json> retry(const std::string& id);

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace tra::station::eval
