// What a job sees inside its worker process: its id, validated config and data folder, a stop
// flag set by SIGTERM (and SIGUSR1, which also asks for a requeue), and the event channel to the
// server (metrics, frames, log lines): a pipe, or TCP back from a cluster node (event_channel.h).
#pragma once

#include <atomic>
#include <memory>
#include <mutex>
#include <cstdint>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "backend/jobs/event_channel.h"
#include "backend/telemetry/telemetry.h"

namespace segnav::backend::jobs {

class JobContext {
 public:
  // No sink: events are dropped (a job run by hand, outside a server, or a rank other than 0).
  JobContext(std::int64_t job_id, nlohmann::json config, std::string data_dir, std::unique_ptr<EventSink> sink);

  std::int64_t job_id() const { return job_id_; }
  const nlohmann::json& config() const { return config_; }
  const std::string& data_dir() const { return data_dir_; }
  std::string job_dir() const;  // DATA/jobs/<id>, created on demand

  bool stop_requested() const;
  static void request_stop();  // async-signal-safe; installed for SIGTERM/SIGINT by the worker
  // SIGUSR1 (a Slurm preemption notice): stop, save the resume state, and be requeued.
  static bool preempted();
  // Waits until the server holds every event sent (TCP); false when it does not in timeout_s.
  bool flush(double timeout_s) { return sink_ ? sink_->flush(timeout_s) : true; }

  void metric(const std::string& kind, std::int64_t step, const nlohmann::json& values);
  // `header` gets "stream" and "t" (now) added; `jpeg` is the encoded image.
  void frame(const std::string& stream, nlohmann::json header, const std::vector<unsigned char>& jpeg);
  void log(const std::string& line);  // to the job log (stderr) and live to viewers
  // A checkpoint file this job wrote (kind: goalreacher | segmenter), for the server's registry
  // (GET /api/checkpoints). The path is made absolute, ready for an eval job's checkpoint field.
  void checkpoint(const std::string& kind, const std::string& path, std::int64_t step, const nlohmann::json& metrics);
  // A finished episode's trajectory for replay (store::Trajectory); the server keeps the newest
  // `cap` of the job's and drops the oldest.
  void trajectory(const std::string& scene_id, const std::string& episode_id, const nlohmann::json& trajectory, int cap);

  // The job's DDS telemetry, published by the worker itself (null when the job's config has
  // "dds": false, or when no participant could be created: the job runs on and says so).
  telemetry::Telemetry* telemetry() { return telemetry_.get(); }
  void start_telemetry();

 private:
  void send(EventType type, const std::string& payload);

  std::int64_t job_id_;
  nlohmann::json config_;
  std::string data_dir_;
  std::unique_ptr<EventSink> sink_;
  // Events may come from several threads (a training job's actor streams frames while its learner
  // reports metrics): one event is written whole before the next.
  std::mutex send_mutex_;
  bool channel_broken_ = false;
  std::unique_ptr<telemetry::Telemetry> telemetry_;
};

// The worker process: reads job `job_id` from DATA/segnav.db, runs its kind with the event channel
// the environment names (event_sink_from_environment), and returns the exit status. Under srun
// (SLURM_PROCID set) only rank 0 sends events; every rank records how it ended in
// SEGNAV_RANK_DIR/rank-R.json for the launcher (slurm_launch.h). A rank that stops because a
// peer died exits with kPeerLostStatus.
int run_worker(std::int64_t job_id, const std::string& data_dir);

inline constexpr int kPeerLostStatus = 75;  // EX_TEMPFAIL: nothing wrong here; a peer rank was lost
int run_worker(std::int64_t job_id, const std::string& data_dir);

}  // namespace segnav::backend::jobs
