// The policy-training job kinds, "train-goalreacher" and "train-lstde": DAgger from the follower,
// then PPO, in a worker process, streaming live frames of environment 0, the training curves and every episode,
// and publishing the train/episode DDS topics. Checkpoints go to the job's folder.
#include <atomic>
#include <chrono>
#include <filesystem>

#include "backend/jobs/builtin_kinds.h"
#include "backend/jobs/frame_composer.h"
#include "backend/jobs/job_context.h"
#include "backend/jobs/run_placement.h"
#include "models/core/torch_runtime.h"
#include "models/lstde/lstde_training.h"
#include "models/rl/trainer.h"

namespace segnav::backend::jobs {
namespace {

using Clock = std::chrono::steady_clock;

// The hooks every policy-training job streams with: curves and episodes to the store and DDS,
// live frames of environment 0 at `stream_fps`, checkpoints registered under `model`.
struct TrainStreaming {
  JobContext& job;
  std::string model;
  float success_distance;
  double stream_fps;
  FrameComposer composer{80};
  Clock::time_point next_frame = Clock::now();
  // Written by the learner (on_update), read by the actor (on_episode) when training overlaps.
  std::atomic<long long> step = 0;

  models::rl::TrainHooks hooks() {
    models::rl::TrainHooks h;
    h.on_update = [this](const models::rl::TrainProgress& p) {
      step = p.step;
      job.metric("train", p.step, p.to_json());
      if (auto* tel = job.telemetry())
        tel->train({p.step, p.policy_loss, p.value_loss, p.entropy, p.total_loss, p.learning_rate, p.steps_per_s});
    };
    h.on_episode = [this](const sim::task::EpisodeOutcome& o, double episode_return) {
      const auto m = sim::task::compute_metrics(o, success_distance);
      auto values = sim::task::to_json(o, m);
      values["return"] = episode_return;
      job.metric("episode", step.load(), values);
      if (auto* tel = job.telemetry())
        tel->episode({o.episode_id, o.scene_id, o.goal_category, o.success, m.spl, m.soft_spl, m.dts, o.steps,
                      m.path_length, o.collisions});
    };
    h.on_step = [this](sim::env::VectorEnv& envs) {
      const auto now = Clock::now();
      if (stream_fps > 0 && now >= next_frame && envs.size() > 0) {
        next_frame = now + std::chrono::microseconds(static_cast<long long>(1e6 / stream_fps));
        composer.stream(job, envs.env(0));
      }
      return !job.stop_requested();
    };
    h.stop_requested = [this] { return job.stop_requested(); };
    h.on_checkpoint = [this](const std::string& path, const models::rl::TrainProgress& p) {
      job.checkpoint(model, path, p.step, p.to_json());
    };
    return h;
  }
};

// The job fields every policy-training kind applies to its schedule.
void apply_schedule_fields(const nlohmann::json& c, models::policy::TrainScheduleConfig& t) {
  t.envs = c["envs"].get<int>();
  t.rollout_steps = c["rollout_steps"].get<int>();
  t.dagger_steps = c["dagger_steps"].get<long long>();
  t.ppo_steps = c["ppo_steps"].get<long long>();
  t.seed = static_cast<std::uint64_t>(c["seed"].get<int>());
  t.threads = c["threads"].get<int>();
}

std::string config_file_of(const nlohmann::json& c) {
  const std::string file = c["config_file"].get<std::string>();
  SEGNAV_CHECK(file.find("..") == std::string::npos, "config_file must not contain '..'");
  return file;
}

void log_result(JobContext& job, const models::rl::TrainResult& result) {
  job.log("trained " + std::to_string(result.step) + " steps in " + std::to_string(static_cast<int>(result.seconds)) +
          " s; checkpoint " + result.checkpoint + "; last " + result.last.to_json().dump());
}

int run_train_goalreacher(JobContext& job) {
  const auto& c = job.config();
  models::rl::TrainOptions o;
  if (const auto file = config_file_of(c); !file.empty()) o.config = models::policy::GoalReacherConfig::load(file);
  apply_schedule_fields(c, o.config.train);
  o.config.task.rgb = true;  // the live view shows RGB
  o.config.validate();
  o.out_dir = job.job_dir();
  o.resume = c["resume"].get<std::string>();
  place_run(job, o, "goalreacher");
  models::configure_torch(c["threads"].get<int>());
  job.log("training GoalReacher: " + std::to_string(o.config.total_steps()) + " steps, " +
          std::to_string(o.config.train.envs) + " environments, checkpoints in " + o.out_dir);
  TrainStreaming streaming{job, "goalreacher", o.config.task.success_distance, c["stream_fps"].get<double>()};
  log_result(job, models::rl::train_goalreacher(o, streaming.hooks()));
  return 0;
}

int run_train_lstde(JobContext& job) {
  const auto& c = job.config();
  models::lstde::LstdeTrainOptions o;
  if (const auto file = config_file_of(c); !file.empty()) o.config = models::lstde::LstdeConfig::load(file);
  apply_schedule_fields(c, o.config.train);
  o.config.setting = models::lstde::setting_from_name(c["setting"].get<std::string>());
  o.config.mask_probability = c["mask_probability"].get<float>();
  o.config.prior_scenes = c["prior_scenes"].get<std::string>();
  o.config.task.rgb = true;  // the live view shows RGB
  o.config.validate();
  o.out_dir = job.job_dir();
  o.resume = c["resume"].get<std::string>();
  place_run(job, o, "lstde");
  models::configure_torch(c["threads"].get<int>());
  job.log("training L-sTDE (setting " + std::string(models::lstde::setting_name(o.config.setting)) + ", S and G masked in " +
          std::to_string(o.config.training_mask_probability()) + " of the episodes): " +
          std::to_string(o.config.train.total_steps()) + " steps, checkpoints in " + o.out_dir);
  TrainStreaming streaming{job, "lstde", o.config.task.success_distance, c["stream_fps"].get<double>()};
  log_result(job, models::lstde::train_lstde(o, streaming.hooks()));
  return 0;
}

// The fields the policy-training kinds share (their defaults sized for a watched run).
std::vector<FieldSpec> schedule_fields() {
  return {
      {"resume", "string", "", "checkpoint to continue from (empty: start fresh)", {}, {}, {}},
      {"envs", "integer", 8, "environments (scenes) run side by side", 1, 64, {}},
      {"rollout_steps", "integer", 64, "rollout length T per update", 8, 1024, {}},
      {"dagger_steps", "integer", 200000, "environment steps of DAgger from the follower", 0, 1e12, {}},
      {"ppo_steps", "integer", 0, "environment steps of PPO fine-tuning after DAgger", 0, 1e12, {}},
      {"threads", "integer", 2, "worker and torch threads", 1, 64, {}},
      {"seed", "integer", 0, "seed", 0, 1000000000, {}},
      {"stream_fps", "number", 5.0, "live frames per second of environment 0 (0: no frames)", 0, 60, {}},
  };
}

TrainCharts training_charts() {
  return {"environment steps",
          {{"Losses", {"total_loss", "policy_loss", "value_loss", "entropy"}, false, ""},
           {"Quality", {"success", "spl", "accuracy"}, false,
            "training rollouts: mixed with the teacher during DAgger (beta), the policy alone under PPO"},
           {"Reward", {"reward"}, false, "mean per step"},
           {"Optimisation", {"learning_rate", "clip_fraction", "beta"}, false, ""},
           {"Throughput", {"steps_per_s"}, false, "environment steps/s"}},
          {"step", "total_steps", "updates", "episodes", "elapsed_s", "phase"}};
}

}  // namespace

void register_train_goalreacher_job(JobKindRegistry& registry) {
  JobKind kind;
  kind.name = "train-goalreacher";
  kind.description =
      "Train GoalReacher (RNN policy on ground-truth goal masks): DAgger from the shortest-path follower, then PPO.";
  kind.charts = training_charts();
  kind.fields = {{"config_file", "string", "", "GoalReacher config JSON on the server (empty: built-in defaults)", {}, {}, {}}};
  for (auto& f : schedule_fields()) kind.fields.push_back(std::move(f));
  kind.run = run_train_goalreacher;
  kind.distributed = true;
  registry.add(std::move(kind));
}

void register_train_lstde_job(JobKindRegistry& registry) {
  JobKind kind;
  kind.name = "train-lstde";
  kind.description =
      "Train L-sTDE's navigation model on ObjectNav (object-relation features gated by the layout expectation, depth, "
      "GRU): DAgger from the shortest-path follower, then PPO; S and G masked as the counterfactual setting asks.";
  kind.charts = training_charts();
  kind.fields = {
      {"config_file", "string", "models/configs/lstde.json", "L-sTDE config JSON on the server (empty: built-in defaults)",
       {}, {}, {}},
      {"setting", "enum", "III",
       "counterfactual setting: I (fact model), II (the counterfactual model: S and G always masked), III (randomly "
       "masked)", {}, {}, {"I", "II", "III"}},
      {"mask_probability", "number", 0.5, "setting III: the share of training episodes with S and G masked", 0, 1, {}},
      {"prior_scenes", "string", "train:50", "training scenes whose views are counted for the layout prior alpha*", {}, {},
       {}},
  };
  for (auto& f : schedule_fields()) kind.fields.push_back(std::move(f));
  kind.run = run_train_lstde;
  kind.distributed = true;
  registry.add(std::move(kind));
}

}  // namespace segnav::backend::jobs
