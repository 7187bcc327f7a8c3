// The local executor: each job is a child process of the server (`segnav worker --job ID --data
// DIR`), its events on a pipe at fd 3; ended when both its pipe is closed (every event read) and
// its exit status is known (SIGCHLD).
#pragma once

#include <sys/types.h>

#include <map>
#include <memory>

#include "backend/jobs/executor.h"

#include <utility>  // before Boost 1.74 asio, whose awaitable.hpp needs std::exchange under C++20
#include <boost/asio.hpp>

namespace segnav::backend::jobs {

struct LocalExecutorConfig {
  std::string data_dir;
  std::string worker_executable;  // this executable
  double stop_timeout_s = 5;      // SIGTERM, then SIGKILL after this long
};

class LocalExecutor : public Executor {
 public:
  LocalExecutor(boost::asio::io_context& io, LocalExecutorConfig config, ExecutorCallbacks callbacks);
  ~LocalExecutor() override;
  std::string name() const override { return "local"; }
  void start(const store::Job& job) override;
  void stop(std::int64_t job) override;
  void kill_all() override;

 private:
  struct Worker;
  void read_events(std::int64_t id);
  void on_sigchld();
  void maybe_end(std::int64_t id);

  boost::asio::io_context& io_;
  LocalExecutorConfig config_;
  ExecutorCallbacks callbacks_;
  boost::asio::signal_set sigchld_;
  std::map<std::int64_t, std::unique_ptr<Worker>> workers_;
};

}  // namespace segnav::backend::jobs
