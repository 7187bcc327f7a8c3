// Where a job's worker runs. The supervisor (supervisor.h) keeps the queue, the states, the
// metrics and the relay to viewers, the same for every executor; an executor only starts a
// worker, asks it to stop, and reports back its events, what the executor knows about it (a Slurm
// job's state, reason and nodes), and how it ended.
//   local  (local_executor.h)  a child process of the server, events over a pipe; the default;
//   slurm  (slurm_executor.h)  an sbatch job on a Slurm cluster, events back over TCP.
#pragma once

#include <cstdint>
#include <functional>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <vector>

#include "backend/jobs/events.h"
#include "backend/store/store.h"

namespace segnav::backend::jobs {

// How a worker ended, as its executor saw it.
struct WorkerEnd {
  std::optional<int> exit_status;  // the process's exit status
  std::optional<int> signal;       // the signal that killed it
  bool cancelled = false;          // cancelled by the cluster (scancel from outside, or a stop)
  std::string error;               // the executor's reason when it has one ("time limit reached")
};

struct ExecutorCallbacks {
  std::function<void(std::int64_t job, std::vector<Event>& events)> events;        // in order
  std::function<void(std::int64_t job, const nlohmann::json& details)> details;  // merged into job.executor
  std::function<void(std::int64_t job, const WorkerEnd& end)> ended;            // once, after every event
};

class Executor {
 public:
  virtual ~Executor() = default;
  virtual std::string name() const = 0;
  // Starts the job's worker; throws segnav::Error saying why it cannot (the job fails with it).
  virtual void start(const store::Job& job) = 0;
  // Asks the worker to stop and save (SIGTERM), then forces it after the stop timeout.
  virtual void stop(std::int64_t job) = 0;
  // On shutdown: ends every worker at once.
  virtual void kill_all() = 0;
};

}  // namespace segnav::backend::jobs
