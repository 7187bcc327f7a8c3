// The Slurm executor: each job is an sbatch job running `segnav launch` (slurm_launch.h), which
// starts the job's tasks with srun. Workers send their events back over TCP (event_server.h) with
// a per-job secret passed in the batch environment. The job's state comes from Slurm
// (`scontrol show job`, polled): pending with its reason, running with its nodes, requeued, and
// how it ended (completed, failed, cancelled, timeout, node failure, out of memory; an end counts
// once two polls in a row report it, since a job being requeued shows one for a moment). A stop is
// `scancel --full --signal=TERM` so the job can save, then `scancel` after the stop timeout.
#pragma once

#include <atomic>
#include <condition_variable>
#include <map>
#include <memory>
#include <mutex>
#include <thread>

#include "backend/jobs/event_server.h"
#include "backend/jobs/executor.h"

namespace segnav::backend::jobs {

struct SlurmExecutorConfig {
  std::string data_dir;           // on a file system the compute nodes share
  std::string worker_executable;  // this executable, at a path the compute nodes share
  std::string partition, account;  // empty: the cluster's defaults
  std::string callback_host = "127.0.0.1";  // where workers reach this server
  std::string bind_host;                    // the event listener's address (empty: callback_host, or 0.0.0.0 for a name)
  int event_port = 0;                       // 0: any free port
  double poll_s = 1;                        // how often Slurm is asked about running jobs
  double stop_timeout_s = 30;               // scancel --signal=TERM, then scancel after this long
  double drain_s = 10;                      // after Slurm says a job ended, how long its stream may still deliver
  std::string default_time_limit;           // sbatch --time for jobs that name none (empty: the partition's)
};

class SlurmExecutor : public Executor {
 public:
  // Throws segnav::Error when sbatch, scontrol or scancel is not on PATH, or the event listener
  // cannot bind.
  SlurmExecutor(boost::asio::io_context& io, SlurmExecutorConfig config, ExecutorCallbacks callbacks);
  ~SlurmExecutor() override;
  std::string name() const override { return "slurm"; }
  void start(const store::Job& job) override;
  void stop(std::int64_t job) override;
  void kill_all() override;
  int event_port() const { return events_.port(); }

  // The batch script for a job (what start() submits).
  std::string batch_script(const store::Job& job) const;

 private:
  struct Tracked;
  void poll_loop();
  void on_record(std::int64_t job, const std::string& output, int status);
  void finish(std::int64_t job, WorkerEnd end);
  void end_now(std::int64_t job);

  boost::asio::io_context& io_;
  SlurmExecutorConfig config_;
  ExecutorCallbacks callbacks_;
  EventServer events_;
  std::map<std::int64_t, std::unique_ptr<Tracked>> tracked_;
  // The poller thread asks Slurm about these (job -> Slurm id), so the io thread never waits on it.
  std::mutex poll_mutex_;
  std::condition_variable poll_wake_;
  std::map<std::int64_t, std::string> polled_;
  bool poll_exit_ = false;
  std::thread poller_;
};

}  // namespace segnav::backend::jobs
