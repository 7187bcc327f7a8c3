// The "train-sac" job kind: SAC PointGoal with rollout worker and evaluation agent processes
// (models/sac), streaming the learner's curves (return, SR, SPL, losses, alpha, updates/s, worker
// steps/s), every training and evaluation episode, live frames of one worker's environment 0,
// and the train/episode DDS topics. Checkpoints go to the job's folder.
#include <chrono>

#include "backend/jobs/frame_composer.h"
#include "backend/jobs/job_context.h"
#include "backend/jobs/job_kind.h"
#include "backend/jobs/job_request.h"
#include "backend/jobs/run_placement.h"
#include "backend/jobs/sac_clients.h"
#include "models/core/torch_runtime.h"

namespace segnav::backend::jobs {
namespace {

using Clock = std::chrono::steady_clock;

struct TrainSacRequest {
  std::string config_file = "models/configs/sac.json", resume;
  int workers = 1, evaluators = 1;
  long long updates = 2000;
  double client_steps_per_s = 20.0;
  int threads = 2, seed = 0;
  double stream_fps = 5.0;
};

const FieldTable<TrainSacRequest>& sac_table() {
  using R = TrainSacRequest;
  static const auto t = FieldTable<R>()
      .add("config_file", &R::config_file, "SAC config JSON on the server (empty: built-in defaults)").path("server")
      .add("resume", &R::resume, "learner checkpoint to continue from (empty: start fresh)").path("server")
      .add("workers", &R::workers, "rollout worker processes", {0, 64})
      .add("evaluators", &R::evaluators, "evaluation agent processes", {0, 16})
      .add("updates", &R::updates, "learner updates", {1, 1e12})
      .add("client_steps_per_s", &R::client_steps_per_s, "steps/s cap per worker and evaluator (0: none)", {0, 1e6})
      .add("threads", &R::threads, "learner torch threads", {1, 64})
      .add("seed", &R::seed, "seed", {0, 1000000000})
      .add("stream_fps", &R::stream_fps, "live frames per second of one worker's environment 0 (0: no frames)", {0, 60});
  return t;
}

int run_train_sac(JobContext& job) {
  const auto request = read_job_request(sac_table(), job.config(), job.data_dir());
  models::sac::LearnerOptions o;
  if (!request.config_file.empty()) o.config = models::sac::SacConfig::load(request.config_file);
  auto& t = o.config.train;
  t.workers = request.workers;
  t.evaluators = request.evaluators;
  t.updates = request.updates;
  t.client_steps_per_s = request.client_steps_per_s;
  t.seed = static_cast<std::uint64_t>(request.seed);
  o.config.validate();
  o.out_dir = job.job_dir();
  o.resume = request.resume;
  // Under srun the learner is rank 0; the other tasks are its clients, the last `evaluators` of
  // them evaluation agents and the rest rollout workers, joining it at the rendezvous address.
  models::rl::DistributedConfig ranks;
  const bool under_srun = place_ranks(job, ranks) && ranks.world_size > 1;
  if (under_srun && ranks.rank > 0) {
    models::sac::ClientOptions client;
    client.role = ranks.rank >= ranks.world_size - t.evaluators ? models::sac::ClientRole::kEvaluator
                                                                : models::sac::ClientRole::kWorker;
    client.master_addr = ranks.master_addr;
    client.master_port = ranks.master_port;
    client.join_timeout_s = t.timeout_s;
    client.threads = t.worker_threads;
    models::configure_torch(t.worker_threads);
    job.log(std::string("SAC ") + (client.role == models::sac::ClientRole::kEvaluator ? "evaluator" : "rollout worker") +
            " for the learner at " + client.master_addr + ":" + std::to_string(client.master_port));
    const auto ended = models::sac::run_client(client);
    job.log("client " + std::to_string(ended.id) + " ended (" + ended.ended + ") after " +
            std::to_string(ended.transitions) + " transitions");
    return 0;
  }
  resume_from_job_state(job, o.resume, o.out_dir, "sac", ranks.world_size, true);
  models::configure_torch(request.threads);
  job.log("training SAC PointGoal: " + std::to_string(t.updates) + " updates, " + std::to_string(t.workers) +
          " workers x " + std::to_string(t.envs_per_worker) + " environments, " + std::to_string(t.evaluators) +
          " evaluators, checkpoints in " + o.out_dir);

  const double stream_fps = request.stream_fps;
  FrameComposer composer(80);
  auto next_frame = Clock::now();
  long long updates = 0;
  models::sac::LearnerHooks hooks;
  hooks.on_progress = [&](const models::sac::SacProgress& p) {
    updates = p.updates;
    job.metric("train", p.updates, p.to_json());
    if (auto* tel = job.telemetry())
      tel->train({p.env_steps, p.last.actor_loss, p.last.critic_loss, p.last.entropy,
                  p.last.actor_loss + p.last.critic_loss, o.config.sac.critic_lr, p.env_steps_per_s});
  };
  hooks.on_log = [&](const std::string& line) { job.log(line); };
  hooks.on_episode = [&](const models::sac::TransitionRecord& r, std::int64_t client) {
    job.metric("episode", updates, {{"success", r.success}, {"spl", r.spl}, {"return", r.episode_return},
                                    {"worker", client}, {"kind", "training"}});
    if (auto* tel = job.telemetry())
      tel->episode({"worker-" + std::to_string(client), "", "", r.success > 0, r.spl, 0, 0, 0, 0, 0});
  };
  hooks.on_evaluation = [&](const models::sac::EvaluationReport& r) {
    job.metric("evaluation", updates, {{"success", r.success}, {"spl", r.spl}, {"soft_spl", r.soft_spl},
                                       {"steps", r.steps}, {"collisions", r.collisions}, {"version", r.version},
                                       {"scene", r.scene}, {"episode", r.episode}});
    if (auto* tel = job.telemetry())
      tel->episode({"eval-" + std::to_string(r.episode), std::to_string(r.scene), "", r.success > 0, r.spl, r.soft_spl, 0,
                    static_cast<int>(r.steps), 0, static_cast<int>(r.collisions)});
  };
  hooks.on_frame = [&](const std::vector<std::uint8_t>& rgb, int height, int width) {
    const auto now = Clock::now();
    if (stream_fps <= 0 || now < next_frame) return;
    next_frame = now + std::chrono::microseconds(static_cast<long long>(1e6 / stream_fps));
    const auto frame = composer.encode("rgb", FrameComposer::mask_overlay(rgb.data(), nullptr, width, height, {}));
    job.frame("rgb", {{"step", updates}, {"width", frame.width}, {"height", frame.height}, {"source", "worker 1, env 0"}},
              frame.jpeg);
  };
  hooks.on_checkpoint = [&](const std::string& path, const models::sac::SacProgress& p) {
    job.checkpoint("sac", path, p.updates, p.to_json());
  };
  hooks.should_stop = [&] { return job.stop_requested(); };
  if (under_srun) {
    o.master_addr = ranks.master_addr;
    o.master_port = ranks.master_port;
    job.log("the learner waits for " + std::to_string(ranks.world_size - 1) + " clients (" + std::to_string(t.evaluators) +
            " of them evaluators) from the job's other tasks");
  }
  const auto result = under_srun ? models::sac::run_learner(o, hooks)
                                 : run_local_learner(o, t.workers, t.evaluators, t.worker_threads, hooks);
  job.log("trained " + std::to_string(result.last.updates) + " updates, " + std::to_string(result.last.env_steps) +
          " environment steps in " + std::to_string(static_cast<int>(result.seconds)) + " s; checkpoint " +
          result.checkpoint);
  return 0;
}

}  // namespace

void register_train_sac_job(JobKindRegistry& registry) {
  JobKind kind;
  kind.name = "train-sac";
  kind.description =
      "Train SAC on PointGoal with continuous control (RGB frame stack + velocities, goal and shortest-path waypoints): "
      "a learner with rollout worker and evaluation agent processes over a TCPStore and Gloo links.";
  kind.charts = {"learner updates",
                 {{"Quality", {"success", "spl", "eval_success", "eval_spl"}, false,
                   "success/spl: the workers' last 100 training episodes (sampled actions); eval_*: the evaluation "
                   "agents' last 100 (deterministic)"},
                  {"Return", {"return"}, false, "training episodes"},
                  {"Losses", {"critic_loss", "actor_loss", "alpha_loss"}, false, ""},
                  {"Temperature", {"alpha", "entropy", "q"}, false, ""},
                  {"Throughput", {"updates_per_s", "env_steps_per_s", "transport_fraction"}, false,
                   "learner updates/s, transitions delivered/s, the learner's share of time on transport"}},
                 {"updates", "total_updates", "env_steps", "version", "workers_alive", "evaluators_alive", "elapsed_s",
                  "phase"}};
  kind.fields = job_fields(sac_table());
  kind.run = run_train_sac;
  kind.distributed = true;  // under Slurm: the learner and its clients as the job's tasks
  registry.add(std::move(kind));
}

}  // namespace segnav::backend::jobs
