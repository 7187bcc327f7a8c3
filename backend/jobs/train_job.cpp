// The "train-goalreacher" job kind: GoalReacher training (DAgger from the follower, then PPO) in a
// worker process, streaming live frames of environment 0, the training curves and every episode,
// and publishing the train/episode DDS topics. Checkpoints go to the job's folder.
#include <atomic>
#include <chrono>
#include <filesystem>

#include "backend/jobs/builtin_kinds.h"
#include "backend/jobs/frame_composer.h"
#include "backend/jobs/job_context.h"
#include "models/core/torch_runtime.h"
#include "models/rl/trainer.h"

namespace segnav::backend::jobs {
namespace {

using Clock = std::chrono::steady_clock;

int run_train_goalreacher(JobContext& job) {
  const auto& c = job.config();
  models::rl::TrainOptions o;
  const std::string file = c["config_file"].get<std::string>();
  if (!file.empty()) {
    SEGNAV_CHECK(file.find("..") == std::string::npos, "config_file must not contain '..'");
    o.config = models::policy::GoalReacherConfig::load(file);
  }
  auto& t = o.config.train;
  t.envs = c["envs"].get<int>();
  t.rollout_steps = c["rollout_steps"].get<int>();
  t.dagger_steps = c["dagger_steps"].get<long long>();
  t.ppo_steps = c["ppo_steps"].get<long long>();
  t.seed = static_cast<std::uint64_t>(c["seed"].get<int>());
  t.threads = c["threads"].get<int>();
  o.config.task.rgb = true;  // the live view shows RGB
  o.config.validate();
  o.out_dir = job.job_dir();
  const std::string resume = c["resume"].get<std::string>();
  if (!resume.empty()) o.resume = resume;
  models::configure_torch(c["threads"].get<int>());
  job.log("training GoalReacher: " + std::to_string(o.config.total_steps()) + " steps, " + std::to_string(t.envs) +
          " environments, checkpoints in " + o.out_dir);

  const double stream_fps = c["stream_fps"].get<double>();
  FrameComposer composer;
  auto next_frame = Clock::now();
  // Written by the learner (on_update), read by the actor (on_episode) when training overlaps.
  std::atomic<long long> step = 0;
  models::rl::TrainHooks hooks;
  hooks.on_update = [&](const models::rl::TrainProgress& p) {
    step = p.step;
    job.metric("train", p.step, p.to_json());
    if (auto* tel = job.telemetry())
      tel->train({p.step, p.policy_loss, p.value_loss, p.entropy, p.total_loss, p.learning_rate, p.steps_per_s});
  };
  hooks.on_episode = [&](const sim::task::EpisodeOutcome& o2, double episode_return) {
    const auto m = sim::task::compute_metrics(o2, o.config.task.success_distance);
    auto values = sim::task::to_json(o2, m);
    values["return"] = episode_return;
    job.metric("episode", step.load(), values);
    if (auto* tel = job.telemetry())
      tel->episode({o2.episode_id, o2.scene_id, o2.goal_category, o2.success, m.spl, m.soft_spl, m.dts, o2.steps,
                    m.path_length, o2.collisions});
  };
  hooks.on_step = [&](sim::env::VectorEnv& envs) {
    const auto now = Clock::now();
    if (stream_fps > 0 && now >= next_frame && envs.size() > 0) {
      next_frame = now + std::chrono::microseconds(static_cast<long long>(1e6 / stream_fps));
      composer.stream(job, envs.env(0));
    }
    return !job.stop_requested();
  };
  hooks.on_checkpoint = [&](const std::string& path, const models::rl::TrainProgress& p) {
    job.checkpoint("goalreacher", path, p.step, p.to_json());
  };
  const auto result = models::rl::train_goalreacher(o, hooks);
  job.log("trained " + std::to_string(result.step) + " steps in " + std::to_string(static_cast<int>(result.seconds)) +
          " s; checkpoint " + result.checkpoint + "; last " + result.last.to_json().dump());
  return 0;
}

}  // namespace

void register_train_goalreacher_job(JobKindRegistry& registry) {
  JobKind kind;
  kind.name = "train-goalreacher";
  kind.description =
      "Train GoalReacher (RNN policy on ground-truth goal masks): DAgger from the shortest-path follower, then PPO.";
  kind.charts = {"environment steps",
                 {{"Losses", {"total_loss", "policy_loss", "value_loss", "entropy"}, false, ""},
                  {"Quality", {"success", "spl", "accuracy"}, false,
                   "training rollouts: mixed with the teacher during DAgger (beta), the policy alone under PPO"},
                  {"Reward", {"reward"}, false, "mean per step"},
                  {"Optimisation", {"learning_rate", "clip_fraction", "beta"}, false, ""},
                  {"Throughput", {"steps_per_s"}, false, "environment steps/s"}},
                 {"step", "total_steps", "updates", "episodes", "elapsed_s", "phase"}};
  kind.fields = {
      {"config_file", "string", "", "GoalReacher config JSON on the server (empty: built-in defaults)", {}, {}, {}},
      {"resume", "string", "", "checkpoint to continue from (empty: start fresh)", {}, {}, {}},
      {"envs", "integer", 8, "environments (scenes) run side by side", 1, 64, {}},
      {"rollout_steps", "integer", 64, "rollout length T per update", 8, 1024, {}},
      {"dagger_steps", "integer", 200000, "environment steps of DAgger from the follower", 0, 1e12, {}},
      {"ppo_steps", "integer", 0, "environment steps of PPO fine-tuning after DAgger", 0, 1e12, {}},
      {"threads", "integer", 2, "worker and torch threads", 1, 64, {}},
      {"seed", "integer", 0, "seed", 0, 1000000000, {}},
      {"stream_fps", "number", 5.0, "live frames per second of environment 0 (0: no frames)", 0, 60, {}},
  };
  kind.run = run_train_goalreacher;
  registry.add(std::move(kind));
}

}  // namespace segnav::backend::jobs
