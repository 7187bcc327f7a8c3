#include "backend/jobs/supervisor.h"

#include <fcntl.h>
#include <signal.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <array>
#include <filesystem>

#include "sims/core/check.h"

extern char** environ;

namespace segnav::backend::jobs {

namespace asio = boost::asio;

struct Supervisor::Worker {
  pid_t pid = -1;
  asio::posix::stream_descriptor pipe;
  EventDecoder decoder;
  asio::steady_timer kill_timer;
  std::array<char, 1 << 16> buffer{};
  bool stop_requested = false;
  bool exited = false, pipe_closed = false;
  int wait_status = 0;
  std::string last_error;
  Worker(asio::io_context& io, int fd) : pipe(io, fd), kill_timer(io) {}
};

Supervisor::Supervisor(asio::io_context& io, store::Store& store, SupervisorConfig config, SupervisorListener listener)
    : io_(io), store_(store), config_(std::move(config)), listener_(std::move(listener)), sigchld_(io, SIGCHLD) {
  store_.fail_interrupted_jobs();  // running when the last server died: nobody supervised their end
  for (auto& j : store_.jobs()) jobs_.emplace(j.id, std::move(j));
  sigchld_.async_wait([this](const boost::system::error_code& ec, int) {
    if (!ec) on_sigchld();
  });
  start_queued();
}

Supervisor::~Supervisor() {
  for (auto& [id, w] : running_)
    if (w->pid > 0 && !w->exited) ::kill(w->pid, SIGKILL);
}

int Supervisor::queued() const {
  int n = 0;
  for (const auto& [id, j] : jobs_) n += j.state == store::JobState::kQueued;
  return n;
}

std::optional<store::Job> Supervisor::job(std::int64_t id) const {
  const auto it = jobs_.find(id);
  if (it == jobs_.end()) return std::nullopt;
  return it->second;
}

void Supervisor::set_state(store::Job& job) {
  store_.update_job(job);
  if (listener_.text) listener_.text(job.id, nlohmann::json{{"type", "state"}, {"job", job.to_json()}}.dump());
}

store::Job Supervisor::submit(const std::string& kind, const nlohmann::json& config) {
  store::Job job = store_.create_job(kind, config);
  jobs_.emplace(job.id, job);
  start_queued();
  return jobs_.at(job.id);
}

std::optional<store::Job> Supervisor::stop(std::int64_t id) {
  auto it = jobs_.find(id);
  if (it == jobs_.end()) return std::nullopt;
  store::Job& job = it->second;
  if (job.state == store::JobState::kQueued) {
    job.state = store::JobState::kStopped;
    job.finished_at = store::now_seconds();
    set_state(job);
  } else if (job.state == store::JobState::kRunning) {
    auto& w = *running_.at(id);
    if (!w.stop_requested && !w.exited) {
      w.stop_requested = true;
      ::kill(w.pid, SIGTERM);
      w.kill_timer.expires_after(std::chrono::milliseconds(static_cast<int>(config_.stop_timeout_s * 1000)));
      const pid_t pid = w.pid;
      w.kill_timer.async_wait([this, id, pid](const boost::system::error_code& ec) {
        const auto r = running_.find(id);
        if (!ec && r != running_.end() && !r->second->exited && r->second->pid == pid) ::kill(pid, SIGKILL);
      });
    }
  }
  return job;
}

bool Supervisor::remove(std::int64_t id) {
  auto it = jobs_.find(id);
  if (it == jobs_.end()) return false;
  SEGNAV_CHECK(store::is_finished(it->second.state),
               "job " + std::to_string(id) + " is " + store::job_state_name(it->second.state) + "; stop it first");
  store_.delete_job(id);
  std::error_code ec;
  std::filesystem::remove_all(std::filesystem::path(config_.data_dir) / "jobs" / std::to_string(id), ec);
  jobs_.erase(it);
  return true;
}

void Supervisor::stop_all() {
  for (auto& [id, job] : jobs_)
    if (job.state == store::JobState::kRunning || job.state == store::JobState::kQueued) stop(id);
}

void Supervisor::start_queued() {
  // Oldest queued first.
  for (auto it = jobs_.rbegin(); it != jobs_.rend() && static_cast<int>(running_.size()) < config_.max_running; ++it)
    if (it->second.state == store::JobState::kQueued) spawn(it->second);
}

void Supervisor::spawn(store::Job& job) {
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

  const std::string id = std::to_string(job.id);
  std::vector<std::string> args = {config_.worker_executable, "worker", "--job", id, "--data", config_.data_dir};
  std::vector<char*> argv;
  for (auto& a : args) argv.push_back(a.data());
  argv.push_back(nullptr);
  std::vector<std::string> env_strings;
  for (char** e = environ; *e; ++e)
    if (std::string(*e).rfind("SEGNAV_EVENT_FD=", 0) != 0) env_strings.emplace_back(*e);
  env_strings.emplace_back("SEGNAV_EVENT_FD=3");
  std::vector<char*> envp;
  for (auto& e : env_strings) envp.push_back(e.data());
  envp.push_back(nullptr);

  pid_t pid = -1;
  const int rc = ::posix_spawn(&pid, config_.worker_executable.c_str(), &actions, nullptr, argv.data(), envp.data());
  posix_spawn_file_actions_destroy(&actions);
  ::close(fds[1]);
  if (rc != 0) {
    ::close(fds[0]);
    job.state = store::JobState::kFailed;
    job.finished_at = store::now_seconds();
    job.error = "cannot start the worker: " + std::string(std::strerror(rc));
    set_state(job);
    return;
  }
  auto worker = std::make_unique<Worker>(io_, fds[0]);
  worker->pid = pid;
  running_.emplace(job.id, std::move(worker));
  job.state = store::JobState::kRunning;
  job.started_at = store::now_seconds();
  set_state(job);
  read_events(job.id);
}

void Supervisor::read_events(std::int64_t id) {
  auto& w = *running_.at(id);
  w.pipe.async_read_some(asio::buffer(w.buffer), [this, id](const boost::system::error_code& ec, std::size_t n) {
    const auto it = running_.find(id);
    if (it == running_.end()) return;
    Worker& worker = *it->second;
    if (n > 0) {
      worker.decoder.feed(worker.buffer.data(), n);
      std::vector<store::Metric> metrics;
      while (auto event = worker.decoder.next()) {
        if (event->type == EventType::kMetric) {
          const auto j = nlohmann::json::parse(event->payload, nullptr, false);
          if (j.is_object() && j.contains("kind") && j.contains("values"))
            metrics.push_back({0, id, j["kind"].get<std::string>(), j.value("step", std::int64_t{0}),
                               j.value("time", store::now_seconds()), j["values"]});
        } else {
          handle_event(id, worker, *event);
        }
      }
      // Metrics are stored before they are relayed: a viewer never sees what the store lacks.
      store_.add_metrics(metrics);
      auto& job = jobs_.at(id);
      for (const auto& m : metrics) {
        if (m.kind == "summary") job.summary = m.values;
        if (listener_.text) listener_.text(id, nlohmann::json{{"type", "metric"}, {"metric", m.to_json()}}.dump());
      }
      if (!metrics.empty() && metrics.back().kind == "summary") store_.update_job(job);
    }
    if (ec || worker.decoder.broken()) {
      worker.pipe_closed = true;
      maybe_finish(id);
      return;
    }
    read_events(id);
  });
}

void Supervisor::handle_event(std::int64_t id, Worker& worker, const Event& event) {
  if (event.type == EventType::kFrame) {
    if (listener_.frame) listener_.frame(id, std::make_shared<const std::string>(event.payload));
  } else if (event.type == EventType::kLog) {
    if (event.payload.rfind("error: ", 0) == 0) worker.last_error = event.payload.substr(7);
    if (listener_.text) listener_.text(id, nlohmann::json{{"type", "log"}, {"line", event.payload}}.dump());
  } else if (event.type == EventType::kTrajectory) {
    const auto j = nlohmann::json::parse(event.payload, nullptr, false);
    if (!j.is_object() || !j.contains("episode_id") || !j.contains("trajectory")) return;
    store_.add_trajectory(id, j.value("scene_id", std::string()), j["episode_id"].get<std::string>(), j["trajectory"],
                          j.value("cap", 200));
  } else if (event.type == EventType::kCheckpoint) {
    const auto j = nlohmann::json::parse(event.payload, nullptr, false);
    if (!j.is_object() || !j.contains("kind") || !j.contains("path")) return;
    store::Checkpoint c{0, id, j["kind"].get<std::string>(), j["path"].get<std::string>(),
                        j.value("step", std::int64_t{0}), j.value("metrics", nlohmann::json::object()),
                        store::now_seconds()};
    c.id = store_.register_checkpoint(c);
    if (listener_.text) listener_.text(id, nlohmann::json{{"type", "checkpoint"}, {"checkpoint", c.to_json()}}.dump());
  }
}

void Supervisor::on_sigchld() {
  int status = 0;
  pid_t pid;
  while ((pid = ::waitpid(-1, &status, WNOHANG)) > 0) {
    for (auto& [id, w] : running_)
      if (w->pid == pid) {
        w->exited = true;
        w->wait_status = status;
        w->kill_timer.cancel();
        maybe_finish(id);
        break;
      }
  }
  sigchld_.async_wait([this](const boost::system::error_code& ec, int) {
    if (!ec) on_sigchld();
  });
}

void Supervisor::maybe_finish(std::int64_t id) {
  const auto it = running_.find(id);
  if (it == running_.end()) return;
  Worker& w = *it->second;
  // Both: every event the worker wrote is read, and its exit status is known.
  if (!w.exited || !w.pipe_closed) return;
  store::Job& job = jobs_.at(id);
  job.finished_at = store::now_seconds();
  if (WIFEXITED(w.wait_status)) {
    job.exit_status = WEXITSTATUS(w.wait_status);
    // A job asked to stop counts as stopped however it wound down.
    if (w.stop_requested) job.state = store::JobState::kStopped;
    else if (*job.exit_status == 0) job.state = store::JobState::kSucceeded;
    else {
      job.state = store::JobState::kFailed;
      job.error = w.last_error.empty() ? "worker exited with status " + std::to_string(*job.exit_status) : w.last_error;
    }
  } else if (WIFSIGNALED(w.wait_status)) {
    const int sig = WTERMSIG(w.wait_status);
    job.exit_status = 128 + sig;
    job.state = w.stop_requested ? store::JobState::kStopped : store::JobState::kFailed;
    if (!w.stop_requested) job.error = "worker killed by signal " + std::to_string(sig) + " (" + strsignal(sig) + ")";
  }
  running_.erase(it);
  set_state(job);
  start_queued();
}

}  // namespace segnav::backend::jobs
