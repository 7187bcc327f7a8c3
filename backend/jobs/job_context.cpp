#include "backend/jobs/job_context.h"

#include <sys/prctl.h>
#include <unistd.h>

#include <cerrno>
#include <chrono>
#include <csignal>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <iostream>

#include "backend/jobs/job_kind.h"
#include "backend/store/store.h"
#include "models/rl/distributed_config.h"
#include "sims/core/atomic_file.h"
#include "sims/core/check.h"
#include "sims/core/environment.h"

namespace segnav::backend::jobs {
namespace {

volatile std::sig_atomic_t g_stop = 0;
volatile std::sig_atomic_t g_preempted = 0;

void on_stop_signal(int) { g_stop = 1; }
void on_preempt_signal(int) {
  g_preempted = 1;
  g_stop = 1;
}

int slurm_rank() { return env_int("SLURM_PROCID", 0); }

// For the launcher: how this rank ended ({"status", "preempted", "error"}); none when killed.
void record_rank_end(int status, const std::string& error) {
  const std::string dir = env_text("SEGNAV_RANK_DIR");
  if (dir.empty()) return;
  try {
    std::filesystem::create_directories(dir);
    const nlohmann::json j = {{"status", status}, {"preempted", g_preempted != 0}, {"error", error},
                              {"pid", static_cast<long long>(::getpid())}};
    write_file_atomically((std::filesystem::path(dir) / ("rank-" + std::to_string(slurm_rank()) + ".json")).string(), j.dump());
  } catch (const std::exception& e) {
    std::cerr << "warning: cannot record this rank's end in " << dir << ": " << e.what() << std::endl;
  }
}

}  // namespace

JobContext::JobContext(std::int64_t job_id, nlohmann::json config, std::string data_dir, std::unique_ptr<EventSink> sink)
    : job_id_(job_id), config_(std::move(config)), data_dir_(std::move(data_dir)), sink_(std::move(sink)) {}

std::string JobContext::job_dir() const {
  const auto dir = std::filesystem::path(data_dir_) / "jobs" / std::to_string(job_id_);
  std::filesystem::create_directories(dir);
  return dir.string();
}

bool JobContext::stop_requested() const { return g_stop != 0; }

void JobContext::request_stop() { g_stop = 1; }

bool JobContext::preempted() { return g_preempted != 0; }

void JobContext::send(EventType type, const std::string& payload) {
  std::lock_guard<std::mutex> lock(send_mutex_);
  if (!sink_ || channel_broken_) return;
  if (!sink_->send(type, payload)) {
    // The server is gone, and with it whoever would read this job's results: stop the job.
    channel_broken_ = true;
    request_stop();
  }
}

void JobContext::trajectory(const std::string& scene_id, const std::string& episode_id, const nlohmann::json& trajectory,
                            int cap) {
  send(EventType::kTrajectory,
       nlohmann::json{{"scene_id", scene_id}, {"episode_id", episode_id}, {"cap", cap}, {"trajectory", trajectory}}.dump());
}

void JobContext::metric(const std::string& kind, std::int64_t step, const nlohmann::json& values) {
  send(EventType::kMetric, nlohmann::json{{"kind", kind}, {"step", step}, {"time", store::now_seconds()}, {"values", values}}.dump());
}

void JobContext::checkpoint(const std::string& kind, const std::string& path, std::int64_t step,
                            const nlohmann::json& metrics) {
  const std::string absolute = std::filesystem::absolute(path).lexically_normal().string();
  send(EventType::kCheckpoint, nlohmann::json{{"kind", kind}, {"path", absolute}, {"step", step}, {"metrics", metrics}}.dump());
}

void JobContext::frame(const std::string& stream, nlohmann::json header, const std::vector<unsigned char>& jpeg) {
  header["stream"] = stream;
  header["t_sent"] = store::now_seconds();
  if (!header.contains("t")) header["t"] = header["t_sent"];
  const std::string text = header.dump();
  SEGNAV_ASSERT(text.size() < 256);
  std::string payload;
  payload.reserve(1 + text.size() + jpeg.size());
  payload.push_back(static_cast<char>(text.size()));
  payload += text;
  payload.append(reinterpret_cast<const char*>(jpeg.data()), jpeg.size());
  send(EventType::kFrame, payload);
}

void JobContext::log(const std::string& line) {
  std::cerr << line << std::endl;
  send(EventType::kLog, line);
}

void JobContext::start_telemetry() {
  if (!config_.value("dds", false)) return;
  telemetry::TelemetryConfig tc;
  tc.domain = config_.value("dds_domain", 0);
  tc.linger_s = config_.value("dds_linger_s", 0.0);
  tc.job = std::to_string(job_id_);
  auto t = std::make_unique<telemetry::Telemetry>(tc);
  if (!t->ok()) {
    log("warning: DDS telemetry unavailable, the job runs without it: " + t->error());
    metric("status", 0, {{"dds", "unavailable"}, {"reason", t->error()}});
    return;
  }
  telemetry_ = std::move(t);
  log("DDS telemetry on domain " + std::to_string(tc.domain) + ": rt/segnav/" + tc.job + "/...");
  if (const double wait_s = config_.value("dds_wait_s", 0.0); wait_s > 0) {
    const auto start = std::chrono::steady_clock::now();
    const bool matched = telemetry_->wait_for_subscriber(wait_s);
    const double waited = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    char line[160];
    std::snprintf(line, sizeof line, matched ? "DDS: a subscriber matched after %.1f s" : "DDS: no subscriber matched in %.0f s; the job runs without one",
                  matched ? waited : wait_s);
    log(line);
  }
}

int run_worker(std::int64_t job_id, const std::string& data_dir) {
  // A worker outlives no server: when the parent dies, this process gets SIGTERM.
  const pid_t parent = ::getppid();
  ::prctl(PR_SET_PDEATHSIG, SIGTERM);
  if (::getppid() != parent) g_stop = 1;
  std::signal(SIGTERM, on_stop_signal);
  std::signal(SIGINT, on_stop_signal);
  std::signal(SIGUSR1, on_preempt_signal);
  std::signal(SIGPIPE, SIG_IGN);

  std::optional<store::Job> job;
  {
    store::Store db((std::filesystem::path(data_dir) / "segnav.db").string(), true);
    job = db.job(job_id);
  }
  SEGNAV_CHECK(job.has_value(), "job " + std::to_string(job_id) + " is not in " + data_dir + "/segnav.db");
  const JobKind* kind = builtin_job_kinds().find(job->kind);
  SEGNAV_CHECK(kind != nullptr, "job " + std::to_string(job_id) + ": unknown kind '" + job->kind + "'");
  // Under srun only rank 0 speaks for the job; the others' log lines go to the Slurm output file.
  const int rank = slurm_rank();
  std::unique_ptr<EventSink> sink;
  try {
    if (rank == 0) sink = event_sink_from_environment(job_id);
  } catch (const std::exception& e) {
    std::cerr << "error: " << e.what() << std::endl;
    record_rank_end(1, e.what());
    return 1;
  }
  JobContext context(job_id, validate_config(*kind, job->config), data_dir, std::move(sink));
  std::string where = "pid " + std::to_string(::getpid());
  if (const char* tasks = std::getenv("SLURM_NTASKS"))
    where += ", rank " + std::to_string(rank) + " of " + tasks + " on " + host_name();
  context.log("job " + std::to_string(job_id) + " (" + job->kind + ") started, " + where);
  context.start_telemetry();
  auto publish_status = [&](const std::string& state, const std::string& message) {
    if (auto* t = context.telemetry()) t->status(state, message);
  };
  publish_status("running", job->kind);
  int status = 1;
  std::string error;
  try {
    status = kind->run(context);
    const bool stopped = context.stop_requested();
    context.log(JobContext::preempted() ? "preempted: stopped with its resume state saved" : stopped ? "stopped on request" : "finished");
    publish_status(stopped ? "stopped" : (status == 0 ? "succeeded" : "failed"), "exit status " + std::to_string(status));
  } catch (const models::rl::PeerLostError& e) {
    // Not this job's failure: the launcher restarts it without the lost rank.
    error = e.what();
    context.log(std::string("peer lost: ") + e.what());
    status = kPeerLostStatus;
  } catch (const std::exception& e) {
    error = e.what();
    context.log(std::string("error: ") + e.what());
    publish_status("failed", e.what());
    status = 1;
  }
  if (!context.flush(30)) std::cerr << "warning: the server did not acknowledge every event within 30 s" << std::endl;
  record_rank_end(status, error);
  return status;
}

}  // namespace segnav::backend::jobs
