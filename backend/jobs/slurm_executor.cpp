#include "backend/jobs/slurm_executor.h"

#include <filesystem>
#include <fstream>
#include <iostream>

#include "backend/jobs/event_channel.h"
#include "backend/jobs/slurm_commands.h"
#include "sims/core/atomic_file.h"
#include "sims/core/check.h"

namespace segnav::backend::jobs {

namespace asio = boost::asio;
namespace fs = std::filesystem;

struct SlurmExecutor::Tracked {
  explicit Tracked(asio::io_context& io) : stop_timer(io), drain_timer(io) {}
  std::string slurm_id;
  bool stopping = false;
  bool connected = false;
  std::optional<WorkerEnd> end;  // Slurm says it ended; waiting for the stream to drain
  // A job being requeued can show a terminal state for a moment (the batch step killed for the
  // requeue): an end counts once two polls in a row report it, with no requeue in between.
  std::optional<std::string> ending;  // the Restarts count the first report had
  asio::steady_timer stop_timer, drain_timer;
};

namespace {

std::string quoted(const std::string& s) {
  std::string out = "'";
  for (char c : s) out += c == '\'' ? std::string("'\\''") : std::string(1, c);
  return out + "'";
}

bool is_address(const std::string& host) {
  boost::system::error_code ec;
  asio::ip::make_address(host, ec);
  return !ec;
}

// What an ended Slurm job state means for the job.
std::optional<WorkerEnd> end_of(const std::map<std::string, std::string>& r) {
  const auto get = [&](const char* key) {
    const auto it = r.find(key);
    return it == r.end() ? std::string() : it->second;
  };
  const std::string state = get("JobState");
  WorkerEnd end;
  const std::string code = get("ExitCode");  // "status:signal"
  if (const auto colon = code.find(':'); colon != std::string::npos) {
    end.exit_status = std::atoi(code.substr(0, colon).c_str());
    if (const int sig = std::atoi(code.substr(colon + 1).c_str()); sig > 0 && *end.exit_status == 0) end.signal = sig;
  }
  if (state == "COMPLETED" || state == "FAILED") return end;
  if (state == "CANCELLED") {
    end.cancelled = true;
    end.signal.reset();
    end.error = "cancelled in Slurm (scancel) outside segnav";
    return end;
  }
  if (state == "TIMEOUT") end.error = "the job reached its Slurm time limit (" + get("TimeLimit") + ")";
  else if (state == "NODE_FAIL") end.error = "Slurm reports a node failure on " + get("NodeList");
  else if (state == "OUT_OF_MEMORY") end.error = "Slurm killed the job: out of memory";
  else if (state == "BOOT_FAIL") end.error = "Slurm could not boot the job's nodes";
  else if (state == "DEADLINE") end.error = "the job reached its Slurm deadline";
  else if (state == "PREEMPTED") end.error = "the job was preempted and not requeued";
  else return std::nullopt;  // PENDING, RUNNING, COMPLETING, REQUEUED, SUSPENDED, ...
  end.signal.reset();
  if (!end.exit_status || *end.exit_status == 0) end.exit_status = 1;
  return end;
}

}  // namespace

SlurmExecutor::SlurmExecutor(asio::io_context& io, SlurmExecutorConfig config, ExecutorCallbacks callbacks)
    : io_(io),
      config_(std::move(config)),
      callbacks_(std::move(callbacks)),
      events_(io,
              !config_.bind_host.empty() ? config_.bind_host
              : is_address(config_.callback_host) ? config_.callback_host
                                                  : "0.0.0.0",
              config_.event_port,
              EventServerCallbacks{
                  [this](std::int64_t job, std::vector<Event>& e) {
                    if (tracked_.count(job) && callbacks_.events) callbacks_.events(job, e);
                  },
                  [this](std::int64_t job, bool connected) {
                    const auto it = tracked_.find(job);
                    if (it == tracked_.end()) return;
                    it->second->connected = connected;
                    if (!connected && it->second->end) end_now(job);  // drained
                  },
                  [](const std::string& line) { std::cerr << "segnav serve: " << line << std::endl; }}) {
  for (const char* tool : {"sbatch", "scontrol", "scancel"})
    SEGNAV_CHECK(!find_on_path(tool).empty(), std::string("--executor slurm needs Slurm's ") + tool +
                                                  " on PATH (Debian: apt-get install slurm-client); it is not there");
  poller_ = std::thread([this] { poll_loop(); });
}

SlurmExecutor::~SlurmExecutor() {
  {
    std::lock_guard<std::mutex> lock(poll_mutex_);
    poll_exit_ = true;
  }
  poll_wake_.notify_all();
  poller_.join();
}

std::string SlurmExecutor::batch_script(const store::Job& job) const {
  const auto& c = job.config;
  const auto dir = fs::path(config_.data_dir) / "jobs" / std::to_string(job.id);
  std::string s = "#!/bin/bash\n";
  s += "#SBATCH --job-name=segnav-" + std::to_string(job.id) + "-" + job.kind + "\n";
  s += "#SBATCH --output=" + (dir / "log.txt").string() + "\n";
  s += "#SBATCH --open-mode=append\n";
  s += "#SBATCH --nodes=" + std::to_string(c.value("nodes", 1)) + "\n";
  s += "#SBATCH --ntasks-per-node=" + std::to_string(c.value("tasks_per_node", 1)) + "\n";
  s += "#SBATCH --cpus-per-task=" + std::to_string(c.value("cpus_per_task", 1)) + "\n";
  const std::string time_limit = c.value("time_limit", std::string());
  if (!time_limit.empty() || !config_.default_time_limit.empty())
    s += "#SBATCH --time=" + (time_limit.empty() ? config_.default_time_limit : time_limit) + "\n";
  if (!config_.partition.empty()) s += "#SBATCH --partition=" + config_.partition + "\n";
  if (!config_.account.empty()) s += "#SBATCH --account=" + config_.account + "\n";
  s += "#SBATCH --requeue\n";
  s += "# segnav job " + std::to_string(job.id) + " (" + job.kind +
       "); its event address and secret come in the batch environment (SEGNAV_EVENT_ADDR, SEGNAV_EVENT_SECRET).\n";
  s += "exec " + quoted(config_.worker_executable) + " launch --job " + std::to_string(job.id) + " --data " +
       quoted(fs::absolute(config_.data_dir).string()) + "\n";
  return s;
}

void SlurmExecutor::start(const store::Job& job) {
  const auto dir = fs::path(config_.data_dir) / "jobs" / std::to_string(job.id);
  fs::create_directories(dir);
  const std::string script = (dir / "slurm.sh").string();
  write_file_atomically(script, batch_script(job));
  fs::permissions(script, fs::perms::owner_all, fs::perm_options::add);
  const std::string secret = random_hex(16);
  events_.expect(job.id, secret);
  const auto result =
      run_command({"sbatch", "--parsable", "--chdir=" + dir.string(), script},
                  {"SEGNAV_EVENT_ADDR=" + config_.callback_host + ":" + std::to_string(events_.port()),
                   "SEGNAV_EVENT_SECRET=" + secret});
  std::string id = result.output.substr(0, result.output.find_first_of(";\n"));
  if (result.status != 0 || id.empty() || id.find_first_not_of("0123456789") != std::string::npos) {
    events_.retire(job.id);
    std::string out = result.output;
    while (!out.empty() && out.back() == '\n') out.pop_back();
    throw Error("sbatch refused job " + std::to_string(job.id) + " (status " + std::to_string(result.status) + "): " + out);
  }
  auto t = std::make_unique<Tracked>(io_);
  t->slurm_id = id;
  tracked_[job.id] = std::move(t);
  if (callbacks_.details)
    callbacks_.details(job.id, {{"executor", "slurm"}, {"slurm_job_id", std::stoll(id)}, {"slurm_state", "PENDING"},
                                {"reason", "submitted"}, {"batch_script", script}});
  {
    std::lock_guard<std::mutex> lock(poll_mutex_);
    polled_[job.id] = id;
  }
  poll_wake_.notify_all();
}

void SlurmExecutor::stop(std::int64_t job) {
  const auto it = tracked_.find(job);
  if (it == tracked_.end() || it->second->stopping) return;
  Tracked& t = *it->second;
  t.stopping = true;
  // The batch step and every task get SIGTERM, save and exit; scancel proper after the timeout.
  run_command({"scancel", "--full", "--signal=TERM", t.slurm_id});
  t.stop_timer.expires_after(std::chrono::milliseconds(static_cast<long long>(config_.stop_timeout_s * 1000)));
  const std::string slurm_id = t.slurm_id;
  t.stop_timer.async_wait([slurm_id](const boost::system::error_code& ec) {
    if (!ec) run_command({"scancel", slurm_id});
  });
}

void SlurmExecutor::kill_all() {
  for (auto& [id, t] : tracked_)
    if (!t->end) run_command({"scancel", t->slurm_id});
}

void SlurmExecutor::poll_loop() {
  std::unique_lock<std::mutex> lock(poll_mutex_);
  while (!poll_exit_) {
    const auto jobs = polled_;
    lock.unlock();
    for (const auto& [job, slurm_id] : jobs) {
      auto result = run_command({"scontrol", "show", "job", "-o", slurm_id});
      asio::post(io_, [this, job = job, result = std::move(result)] { on_record(job, result.output, result.status); });
    }
    lock.lock();
    poll_wake_.wait_for(lock, std::chrono::milliseconds(static_cast<long long>(config_.poll_s * 1000)),
                        [this] { return poll_exit_; });
  }
}

void SlurmExecutor::on_record(std::int64_t job, const std::string& output, int status) {
  const auto it = tracked_.find(job);
  if (it == tracked_.end() || it->second->end) return;
  Tracked& t = *it->second;
  if (status != 0) {
    if (output.find("Invalid job id") != std::string::npos)
      finish(job, WorkerEnd{1, std::nullopt, false, "Slurm no longer knows job " + t.slurm_id});
    return;  // scontrol itself failed (the controller busy): asked again on the next poll
  }
  const auto r = parse_scontrol_record(output);
  const auto get = [&](const char* key) {
    const auto f = r.find(key);
    return f == r.end() ? std::string() : f->second;
  };
  nlohmann::json details = {{"slurm_state", get("JobState")}, {"reason", get("Reason")},
                            {"nodes", get("NodeList") == "(null)" ? "" : get("NodeList")},
                            {"requeues", std::atoi(get("Restarts").c_str())}, {"time_limit", get("TimeLimit")}};
  // The launcher's restarts after a lost rank (the job folder is shared with the compute nodes).
  std::ifstream launch(fs::path(config_.data_dir) / "jobs" / std::to_string(job) / "launch.json");
  if (launch) {
    const auto j = nlohmann::json::parse(launch, nullptr, false);
    if (j.is_object()) {
      details["rank_restarts"] = j.value("restarts", 0);
      details["world_size"] = j.value("world_size", 0);
      details["max_restarts"] = j.value("max_restarts", 0);
    }
  }
  if (callbacks_.details) callbacks_.details(job, details);
  auto end = end_of(r);
  if (!end) {
    t.ending.reset();
    return;
  }
  if (t.ending && *t.ending == get("Restarts")) {
    finish(job, *end);
    return;
  }
  t.ending = get("Restarts");
}

void SlurmExecutor::finish(std::int64_t job, WorkerEnd end) {
  Tracked& t = *tracked_.at(job);
  t.end = std::move(end);
  {
    std::lock_guard<std::mutex> lock(poll_mutex_);
    polled_.erase(job);
  }
  if (!t.connected) {
    end_now(job);
    return;
  }
  // The worker may still be sending its last events: wait for its stream to close.
  t.drain_timer.expires_after(std::chrono::milliseconds(static_cast<long long>(config_.drain_s * 1000)));
  t.drain_timer.async_wait([this, job](const boost::system::error_code& ec) {
    if (!ec) end_now(job);
  });
}

void SlurmExecutor::end_now(std::int64_t job) {
  const auto it = tracked_.find(job);
  if (it == tracked_.end() || !it->second->end) return;
  const WorkerEnd end = *it->second->end;
  it->second->stop_timer.cancel();
  it->second->drain_timer.cancel();
  tracked_.erase(it);
  events_.retire(job);
  if (callbacks_.ended) callbacks_.ended(job, end);
}

}  // namespace segnav::backend::jobs
