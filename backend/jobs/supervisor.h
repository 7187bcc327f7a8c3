// The job supervisor: jobs are child processes (`segnav worker --job ID --data DIR`), at most
// `max_running` at once, the rest queued. It reads each worker's event pipe, stores metrics as
// they arrive, relays everything to the viewers, and records how each job ended: exit 0 ->
// succeeded (or stopped when a stop was asked for), anything else, including SIGKILL -> failed
// with the exit status. Runs on the server's io_context thread; not thread-safe.
#pragma once

#include <sys/types.h>

#include <utility>  // before Boost 1.74 asio, whose awaitable.hpp needs std::exchange under C++20
#include <boost/asio.hpp>
#include <functional>
#include <map>
#include <memory>
#include <string>

#include "backend/jobs/events.h"
#include "backend/store/store.h"

namespace segnav::backend::jobs {

struct SupervisorConfig {
  std::string data_dir;
  std::string worker_executable;  // this executable (run as `worker --job ID --data DIR`)
  int max_running = 2;
  double stop_timeout_s = 5;      // SIGTERM, then SIGKILL after this long
};

// Where the supervisor sends what viewers should see.
struct SupervisorListener {
  std::function<void(std::int64_t job, const std::string& text)> text;      // never dropped
  std::function<void(std::int64_t job, std::shared_ptr<const std::string> frame)> frame;  // droppable
};

class Supervisor {
 public:
  Supervisor(boost::asio::io_context& io, store::Store& store, SupervisorConfig config, SupervisorListener listener);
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

  // Stops every running job (SIGTERM, SIGKILL after the timeout); used on shutdown.
  void stop_all();

 private:
  struct Worker;
  void start_queued();
  void spawn(store::Job& job);
  void read_events(std::int64_t id);
  void handle_event(std::int64_t id, Worker& worker, const Event& event);
  void on_sigchld();
  void maybe_finish(std::int64_t id);
  void set_state(store::Job& job);

  boost::asio::io_context& io_;
  store::Store& store_;
  SupervisorConfig config_;
  SupervisorListener listener_;
  boost::asio::signal_set sigchld_;
  std::map<std::int64_t, store::Job, std::greater<>> jobs_;  // newest first
  std::map<std::int64_t, std::unique_ptr<Worker>> running_;
};

}  // namespace segnav::backend::jobs
