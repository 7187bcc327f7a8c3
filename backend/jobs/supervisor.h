// The job supervisor: at most `max_running` jobs at once, the rest queued, each run by the
// executor (executor.h: child processes here, or a Slurm cluster). It stores each job's metrics as
// its events arrive, relays everything to the viewers, and records how each job ended: exit 0 ->
// succeeded (or stopped when a stop was asked for); cancelled by the cluster -> cancelled; anything
// else, a signal included -> failed with the reason. Runs on the server's io_context thread; not
// thread-safe.
#pragma once

#include <functional>
#include <map>
#include <memory>
#include <string>

#include "backend/jobs/executor.h"
#include "backend/store/store.h"

namespace segnav::backend::jobs {

struct SupervisorConfig {
  std::string data_dir;
  int max_running = 2;
};

// Where the supervisor sends what viewers should see.
struct SupervisorListener {
  std::function<void(std::int64_t job, const std::string& text)> text;      // never dropped
  std::function<void(std::int64_t job, std::shared_ptr<const std::string> frame)> frame;  // droppable
};

using ExecutorFactory = std::function<std::unique_ptr<Executor>(ExecutorCallbacks)>;

class Supervisor {
 public:
  Supervisor(store::Store& store, SupervisorConfig config, SupervisorListener listener, const ExecutorFactory& executor);
  ~Supervisor();

  // Creates the job (config already validated) and starts it when a slot is free.
  store::Job submit(const std::string& kind, const nlohmann::json& config);
  // Graceful stop; a queued job stops at once. Returns the job, or nullopt if unknown.
  std::optional<store::Job> stop(std::int64_t id);
  // Deletes a finished job with its metrics and files; throws segnav::Error when not finished.
  bool remove(std::int64_t id);

  std::optional<store::Job> job(std::int64_t id) const;
  const std::map<std::int64_t, store::Job, std::greater<>>& jobs() const { return jobs_; }
  int running() const { return static_cast<int>(running_.size()); }
  int queued() const;
  const Executor& executor() const { return *executor_; }

  // Stops every running job (gracefully, forced after the executor's timeout); used on shutdown.
  void stop_all();

 private:
  struct Running {
    bool stop_requested = false;
    std::string last_error;  // the worker's last "error: " log line
  };
  void start_queued();
  void start(store::Job& job);
  void on_events(std::int64_t id, std::vector<Event>& events);
  void handle_event(std::int64_t id, Running& running, const Event& event);
  void on_details(std::int64_t id, const nlohmann::json& details);
  void on_ended(std::int64_t id, const WorkerEnd& end);
  void set_state(store::Job& job);

  store::Store& store_;
  SupervisorConfig config_;
  SupervisorListener listener_;
  std::map<std::int64_t, store::Job, std::greater<>> jobs_;  // newest first
  std::map<std::int64_t, Running> running_;
  std::unique_ptr<Executor> executor_;  // last: destroyed first, while the maps it reports into live
};

}  // namespace segnav::backend::jobs
