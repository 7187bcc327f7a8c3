#include "backend/jobs/supervisor.h"

#include <cstring>
#include <filesystem>

#include "sims/core/check.h"

namespace segnav::backend::jobs {

Supervisor::Supervisor(store::Store& store, SupervisorConfig config, SupervisorListener listener,
                       const ExecutorFactory& executor)
    : store_(store), config_(std::move(config)), listener_(std::move(listener)) {
  store_.fail_interrupted_jobs();  // running when the last server died: nobody supervised their end
  for (auto& j : store_.jobs()) jobs_.emplace(j.id, std::move(j));
  executor_ = executor({[this](std::int64_t id, std::vector<Event>& events) { on_events(id, events); },
                        [this](std::int64_t id, const nlohmann::json& details) { on_details(id, details); },
                        [this](std::int64_t id, const WorkerEnd& end) { on_ended(id, end); }});
  start_queued();
}

Supervisor::~Supervisor() {
  if (executor_) executor_->kill_all();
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
  } else if (auto r = running_.find(id); r != running_.end() && !r->second.stop_requested) {
    r->second.stop_requested = true;
    executor_->stop(id);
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
    if (it->second.state == store::JobState::kQueued) start(it->second);
}

void Supervisor::start(store::Job& job) {
  running_.emplace(job.id, Running{});
  job.state = store::JobState::kRunning;
  job.started_at = store::now_seconds();
  try {
    executor_->start(job);
  } catch (const std::exception& e) {
    running_.erase(job.id);
    job.state = store::JobState::kFailed;
    job.finished_at = store::now_seconds();
    job.error = e.what();
    set_state(job);
    return;
  }
  set_state(job);
}

void Supervisor::on_details(std::int64_t id, const nlohmann::json& details) {
  auto it = jobs_.find(id);
  if (it == jobs_.end()) return;
  store::Job& job = it->second;
  if (!job.executor.is_object()) job.executor = nlohmann::json::object();
  const nlohmann::json before = job.executor;
  job.executor.update(details);
  if (job.executor == before) return;
  // Only a running job's row is written here; a starting one is written with its state.
  if (job.state == store::JobState::kRunning && running_.count(id)) set_state(job);
}

void Supervisor::on_events(std::int64_t id, std::vector<Event>& events) {
  auto r = running_.find(id);
  if (r == running_.end()) return;
  std::vector<store::Metric> metrics;
  auto& job = jobs_.at(id);
  for (const auto& event : events) {
    if (event.type == EventType::kMetric) {
      const auto j = nlohmann::json::parse(event.payload, nullptr, false);
      if (!j.is_object() || !j.contains("kind") || !j.contains("values")) continue;
      store::Metric m{0, id, j["kind"].get<std::string>(), j.value("step", std::int64_t{0}),
                      j.value("time", store::now_seconds()), j["values"]};
      if (m.kind == "resume") {
        // A restarted job continues from a saved state at `step`: what it reported after that
        // is gone from its curves, so that they have neither a gap nor a duplicate.
        store_.add_metrics(metrics);
        for (const auto& earlier : metrics)
          if (listener_.text) listener_.text(id, nlohmann::json{{"type", "metric"}, {"metric", earlier.to_json()}}.dump());
        metrics.clear();
        const int removed = store_.delete_metrics_after(id, m.step, {"train", "episode"});
        if (listener_.text)
          listener_.text(id, nlohmann::json{{"type", "rewind"}, {"step", m.step}, {"removed", removed}}.dump());
      }
      metrics.push_back(std::move(m));
    } else {
      handle_event(id, r->second, event);
    }
  }
  // Metrics are stored before they are relayed: a viewer never sees what the store lacks.
  store_.add_metrics(metrics);
  for (const auto& m : metrics) {
    if (m.kind == "summary") job.summary = m.values;
    if (listener_.text) listener_.text(id, nlohmann::json{{"type", "metric"}, {"metric", m.to_json()}}.dump());
  }
  if (!metrics.empty() && metrics.back().kind == "summary") store_.update_job(job);
}

void Supervisor::handle_event(std::int64_t id, Running& running, const Event& event) {
  if (event.type == EventType::kFrame) {
    if (listener_.frame) listener_.frame(id, std::make_shared<const std::string>(event.payload));
  } else if (event.type == EventType::kLog) {
    if (event.payload.rfind("error: ", 0) == 0) running.last_error = event.payload.substr(7);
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

void Supervisor::on_ended(std::int64_t id, const WorkerEnd& end) {
  const auto r = running_.find(id);
  if (r == running_.end()) return;
  const Running running = r->second;
  running_.erase(r);
  store::Job& job = jobs_.at(id);
  job.finished_at = store::now_seconds();
  // A job asked to stop counts as stopped however it wound down.
  const bool stopped = running.stop_requested;
  if (end.signal) {
    job.exit_status = 128 + *end.signal;
    job.state = stopped ? store::JobState::kStopped : store::JobState::kFailed;
    if (!stopped) job.error = "worker killed by signal " + std::to_string(*end.signal) + " (" + strsignal(*end.signal) + ")";
  } else {
    if (end.exit_status) job.exit_status = *end.exit_status;
    const int status = end.exit_status.value_or(1);
    if (stopped) {
      job.state = store::JobState::kStopped;
    } else if (end.cancelled) {
      job.state = store::JobState::kCancelled;
      job.error = end.error.empty() ? "cancelled outside segnav" : end.error;
    } else if (status == 0 && end.error.empty()) {
      job.state = store::JobState::kSucceeded;
    } else {
      job.state = store::JobState::kFailed;
      job.error = !running.last_error.empty() ? running.last_error
                  : !end.error.empty()        ? end.error
                                              : "worker exited with status " + std::to_string(status);
    }
  }
  set_state(job);
  start_queued();
}

}  // namespace segnav::backend::jobs
