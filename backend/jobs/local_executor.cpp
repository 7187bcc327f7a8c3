#include "backend/jobs/local_executor.h"

#include "backend/jobs/process.h"

#include <fcntl.h>
#include <signal.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <array>
#include <cstring>
#include <filesystem>

#include "sims/core/check.h"

namespace segnav::backend::jobs {

namespace asio = boost::asio;

struct LocalExecutor::Worker {
  pid_t pid = -1;
  asio::posix::stream_descriptor pipe;
  EventDecoder decoder;
  asio::steady_timer kill_timer;
  std::array<char, 1 << 16> buffer{};
  bool stopping = false;
  bool exited = false, pipe_closed = false;
  int wait_status = 0;
  Worker(asio::io_context& io, int fd) : pipe(io, fd), kill_timer(io) {}
};

LocalExecutor::LocalExecutor(asio::io_context& io, LocalExecutorConfig config, ExecutorCallbacks callbacks)
    : io_(io), config_(std::move(config)), callbacks_(std::move(callbacks)), sigchld_(io, SIGCHLD) {
  sigchld_.async_wait([this](const boost::system::error_code& ec, int) {
    if (!ec) on_sigchld();
  });
}

LocalExecutor::~LocalExecutor() { kill_all(); }

void LocalExecutor::kill_all() {
  for (auto& [id, w] : workers_)
    if (w->pid > 0 && !w->exited) ::kill(w->pid, SIGKILL);
}

void LocalExecutor::start(const store::Job& job) {
  const auto dir = std::filesystem::path(config_.data_dir) / "jobs" / std::to_string(job.id);
  std::filesystem::create_directories(dir);
  const std::string log_path = (dir / "log.txt").string();

  int fds[2];
  SEGNAV_CHECK(::pipe2(fds, O_CLOEXEC) == 0, "cannot create a pipe for job " + std::to_string(job.id));
  // The child expects the write end at fd 3; dup2 onto 3 clears close-on-exec there.
  posix_spawn_file_actions_t actions;
  posix_spawn_file_actions_init(&actions);
  posix_spawn_file_actions_addopen(&actions, 0, "/dev/null", O_RDONLY, 0);
  posix_spawn_file_actions_addopen(&actions, 1, log_path.c_str(), O_WRONLY | O_CREAT | O_APPEND, 0644);
  posix_spawn_file_actions_adddup2(&actions, 1, 2);
  if (fds[1] == 3) {
    const int moved = ::fcntl(fds[1], F_DUPFD_CLOEXEC, 10);
    ::close(fds[1]);
    fds[1] = moved;
  }
  posix_spawn_file_actions_adddup2(&actions, fds[1], 3);
  // Nothing else of the server's crosses over: not its listening socket, not its connections.
  posix_spawn_file_actions_addclosefrom_np(&actions, 4);

  // The event channel is this pipe, whatever the server's own environment says.
  pid_t pid = -1;
  const int rc = spawn_process(
      {config_.worker_executable, "worker", "--job", std::to_string(job.id), "--data", config_.data_dir},
      job_environment({"SEGNAV_EVENT_FD=3"}, "SEGNAV_EVENT_"), &actions, pid);
  posix_spawn_file_actions_destroy(&actions);
  ::close(fds[1]);
  if (rc != 0) {
    ::close(fds[0]);
    throw Error("cannot start the worker: " + std::string(std::strerror(rc)));
  }
  auto worker = std::make_unique<Worker>(io_, fds[0]);
  worker->pid = pid;
  workers_.emplace(job.id, std::move(worker));
  if (callbacks_.details) callbacks_.details(job.id, {{"executor", "local"}, {"pid", pid}});
  read_events(job.id);
}

void LocalExecutor::stop(std::int64_t id) {
  const auto it = workers_.find(id);
  if (it == workers_.end()) return;
  Worker& w = *it->second;
  if (w.stopping || w.exited) return;
  w.stopping = true;
  ::kill(w.pid, SIGTERM);
  w.kill_timer.expires_after(std::chrono::milliseconds(static_cast<int>(config_.stop_timeout_s * 1000)));
  const pid_t pid = w.pid;
  w.kill_timer.async_wait([this, id, pid](const boost::system::error_code& ec) {
    const auto r = workers_.find(id);
    if (!ec && r != workers_.end() && !r->second->exited && r->second->pid == pid) ::kill(pid, SIGKILL);
  });
}

void LocalExecutor::read_events(std::int64_t id) {
  auto& w = *workers_.at(id);
  w.pipe.async_read_some(asio::buffer(w.buffer), [this, id](const boost::system::error_code& ec, std::size_t n) {
    const auto it = workers_.find(id);
    if (it == workers_.end()) return;
    Worker& worker = *it->second;
    if (n > 0) {
      worker.decoder.feed(worker.buffer.data(), n);
      std::vector<Event> events;
      while (auto event = worker.decoder.next()) events.push_back(std::move(*event));
      if (!events.empty() && callbacks_.events) callbacks_.events(id, events);
    }
    if (ec || worker.decoder.broken()) {
      worker.pipe_closed = true;
      maybe_end(id);
      return;
    }
    read_events(id);
  });
}

void LocalExecutor::on_sigchld() {
  int status = 0;
  pid_t pid;
  while ((pid = ::waitpid(-1, &status, WNOHANG)) > 0) {
    for (auto& [id, w] : workers_)
      if (w->pid == pid) {
        w->exited = true;
        w->wait_status = status;
        w->kill_timer.cancel();
        maybe_end(id);
        break;
      }
  }
  sigchld_.async_wait([this](const boost::system::error_code& ec, int) {
    if (!ec) on_sigchld();
  });
}

void LocalExecutor::maybe_end(std::int64_t id) {
  const auto it = workers_.find(id);
  if (it == workers_.end()) return;
  Worker& w = *it->second;
  // Both: every event the worker wrote is read, and its exit status is known.
  if (!w.exited || !w.pipe_closed) return;
  WorkerEnd end;
  if (WIFEXITED(w.wait_status)) end.exit_status = WEXITSTATUS(w.wait_status);
  else if (WIFSIGNALED(w.wait_status)) end.signal = WTERMSIG(w.wait_status);
  workers_.erase(it);
  if (callbacks_.ended) callbacks_.ended(id, end);
}

}  // namespace segnav::backend::jobs
