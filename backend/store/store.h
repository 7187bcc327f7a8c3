// The job store: jobs, their metrics history and the checkpoint registry, in one SQLite database
// (DATA/segnav.db, WAL). The server is its only writer; workers read their job's config.
// Every write is committed before the call returns, so nothing acknowledged is lost when a worker
// or the server is killed.
#pragma once

#include <cstdint>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <vector>

struct sqlite3;

namespace segnav::backend::store {

// kCancelled: ended by its executor's cluster without a stop from segnav (scancel from outside).
enum class JobState { kQueued, kRunning, kSucceeded, kFailed, kStopped, kCancelled };
const char* job_state_name(JobState state);
bool is_finished(JobState state);

struct Job {
  std::int64_t id = 0;
  std::string kind;
  nlohmann::json config = nlohmann::json::object();
  JobState state = JobState::kQueued;
  double created_at = 0, started_at = 0, finished_at = 0;  // unix seconds; 0 = not yet
  std::optional<int> exit_status;
  std::string error;
  nlohmann::json summary = nlohmann::json::object();
  // Where it ran, as its executor reports it: {"executor": "local", "pid"} or {"executor":
  // "slurm", "slurm_job_id", "slurm_state", "reason", "nodes", "requeues", "restarts", ...}.
  nlohmann::json executor = nlohmann::json::object();
  nlohmann::json to_json() const;
};

struct Metric {
  std::int64_t seq = 0;
  std::int64_t job_id = 0;
  std::string kind;  // step | episode | summary | train
  std::int64_t step = 0;
  double time = 0;
  nlohmann::json values;
  nlohmann::json to_json() const;
};

struct Checkpoint {
  std::int64_t id = 0, job_id = 0;
  std::string kind, path;
  std::int64_t step = 0;
  nlohmann::json metrics;
  double created_at = 0;
  nlohmann::json to_json() const;
};

class Store {
 public:
  // Opens (creating if needed) DATA/segnav.db. Throws segnav::Error naming the file.
  explicit Store(const std::string& path, bool read_only = false);
  ~Store();
  Store(const Store&) = delete;
  Store& operator=(const Store&) = delete;

  Job create_job(const std::string& kind, const nlohmann::json& config);
  std::optional<Job> job(std::int64_t id) const;
  std::vector<Job> jobs() const;  // newest first
  void update_job(const Job& job);  // state, timestamps, exit status, error, summary
  void delete_job(std::int64_t id);  // with its metrics and checkpoint rows
  // Jobs left queued or running by a server that died: running ones become failed
  // ("server stopped while running"); queued ones stay queued. Returns how many were failed.
  int fail_interrupted_jobs();

  std::int64_t add_metric(std::int64_t job_id, const std::string& kind, std::int64_t step, double time,
                          const nlohmann::json& values);
  // Several metrics in one transaction (what a burst of worker events becomes).
  void add_metrics(std::vector<Metric>& metrics);  // fills seq
  // Removes the job's metrics of these kinds with a step past `step` (a job that resumed from a
  // state saved at `step`); returns how many.
  int delete_metrics_after(std::int64_t job_id, std::int64_t step, const std::vector<std::string>& kinds);
  std::vector<Metric> metrics(std::int64_t job_id, std::int64_t since = 0, const std::string& kind = "",
                              int limit = 10000) const;
  // At most about `max_points` of a job's metrics of one kind (after `since`), evenly spaced: every
  // k-th row, k = ceil(rows / max_points), and always the last one, so a chart of 100,000 rows
  // costs the page what one of max_points does. `rows` gets the number of rows there were.
  std::vector<Metric> metrics_downsampled(std::int64_t job_id, const std::string& kind, int max_points,
                                          std::int64_t since = 0, std::int64_t* rows = nullptr) const;

  // Finished episodes' trajectories for replay, newest `cap` per job kept (the oldest dropped
  // first). list: {"scene_id", "episode_id", "steps"} per stored one, oldest first; dropped() how
  // many went.
  void add_trajectory(std::int64_t job_id, const std::string& scene_id, const std::string& episode_id,
                      const nlohmann::json& trajectory, int cap);
  nlohmann::json trajectories(std::int64_t job_id) const;
  std::optional<nlohmann::json> trajectory(std::int64_t job_id, const std::string& scene_id,
                                           const std::string& episode_id) const;
  std::int64_t trajectories_dropped(std::int64_t job_id) const;

  // One row per checkpoint file of a job: a file written again (latest.pt every few updates)
  // updates its row's step, metrics and time, keeping its id. Returns the row's id.
  std::int64_t register_checkpoint(const Checkpoint& checkpoint);
  std::vector<Checkpoint> checkpoints() const;  // newest first

 private:
  void exec(const char* sql) const;
  sqlite3* db_ = nullptr;
  std::string path_;
};

double now_seconds();

}  // namespace segnav::backend::store
