// The policy-training job kinds, "train-goalreacher" and "train-lstde": DAgger from the follower,
// then PPO, in a worker process, streaming live frames of environment 0, the training curves and every episode,
// and publishing the train/episode DDS topics. Checkpoints go to the job's folder.
#include <atomic>
#include <chrono>
#include <filesystem>

#include "backend/jobs/frame_composer.h"
#include "backend/jobs/job_context.h"
#include "backend/jobs/job_kind.h"
#include "backend/jobs/job_request.h"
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

// The fields the policy-training kinds share (their defaults sized for a watched run).
struct ScheduleRequest {
  std::string config_file, resume;
  int envs = 8, rollout_steps = 64;
  long long dagger_steps = 200000, ppo_steps = 0;
  int threads = 2, seed = 0;
  double stream_fps = 5.0;
};

struct TrainGoalReacherRequest {
  ScheduleRequest schedule;
};

struct TrainLstdeRequest {
  ScheduleRequest schedule = [] {
    ScheduleRequest s;
    s.config_file = "models/configs/lstde.json";
    return s;
  }();
  std::string setting = "III";
  float mask_probability = 0.5f;
  std::string prior_scenes = "train:50";
};

// Adds the config file's field to a kind's table.
template <class R>
FieldTable<R>& add_config_file_field(FieldTable<R>& t, const char* help) {
  return t.add("config_file", &R::schedule, &ScheduleRequest::config_file, help).path("server");
}

// Adds the schedule's fields to a kind's table.
template <class R>
FieldTable<R>& add_schedule_fields(FieldTable<R>& t) {
  using S = ScheduleRequest;
  return t.add("resume", &R::schedule, &S::resume, "checkpoint to continue from (empty: start fresh)")
      .path("server")
      .add("envs", &R::schedule, &S::envs, "environments (scenes) run side by side", {1, 64})
      .add("rollout_steps", &R::schedule, &S::rollout_steps, "rollout length T per update", {8, 1024})
      .add("dagger_steps", &R::schedule, &S::dagger_steps, "environment steps of DAgger from the follower", {0, 1e12})
      .add("ppo_steps", &R::schedule, &S::ppo_steps, "environment steps of PPO fine-tuning after DAgger", {0, 1e12})
      .add("threads", &R::schedule, &S::threads, "worker and torch threads", {1, 64})
      .add("seed", &R::schedule, &S::seed, "seed", {0, 1000000000})
      .add("stream_fps", &R::schedule, &S::stream_fps, "live frames per second of environment 0 (0: no frames)", {0, 60});
}

const FieldTable<TrainGoalReacherRequest>& goalreacher_table() {
  static const auto t = [] {
    FieldTable<TrainGoalReacherRequest> t;
    add_config_file_field(t, "GoalReacher config JSON on the server (empty: built-in defaults)");
    add_schedule_fields(t);
    return t;
  }();
  return t;
}

const FieldTable<TrainLstdeRequest>& lstde_table() {
  static const auto t = [] {
    using R = TrainLstdeRequest;
    FieldTable<R> t;
    add_config_file_field(t, "L-sTDE config JSON on the server (empty: built-in defaults)")
        .choice("setting", &R::setting, {"I", "II", "III"},
                "counterfactual setting: I (fact model), II (the counterfactual model: S and G always masked), III "
                "(randomly masked)")
        .add("mask_probability", &R::mask_probability, "setting III: the share of training episodes with S and G masked",
             {0, 1})
        .add("prior_scenes", &R::prior_scenes, "training scenes whose views are counted for the layout prior alpha*");
    add_schedule_fields(t);
    return t;
  }();
  return t;
}

// The request's schedule applied to a config's.
void apply_schedule(const ScheduleRequest& r, models::policy::TrainScheduleConfig& t) {
  t.envs = r.envs;
  t.rollout_steps = r.rollout_steps;
  t.dagger_steps = r.dagger_steps;
  t.ppo_steps = r.ppo_steps;
  t.seed = static_cast<std::uint64_t>(r.seed);
  t.threads = r.threads;
}

void log_result(JobContext& job, const models::rl::TrainResult& result) {
  job.log("trained " + std::to_string(result.step) + " steps in " + std::to_string(static_cast<int>(result.seconds)) +
          " s; checkpoint " + result.checkpoint + "; last " + result.last.to_json().dump());
}

int run_train_goalreacher(JobContext& job) {
  const auto r = read_job_request(goalreacher_table(), job.config(), job.data_dir()).schedule;
  models::rl::TrainOptions o;
  if (!r.config_file.empty()) o.config = models::policy::GoalReacherConfig::load(r.config_file);
  apply_schedule(r, o.config.train);
  o.config.task.rgb = true;  // the live view shows RGB
  o.config.validate();
  o.out_dir = job.job_dir();
  o.resume = r.resume;
  place_run(job, o, "goalreacher");
  models::configure_torch(r.threads);
  job.log("training GoalReacher: " + std::to_string(o.config.total_steps()) + " steps, " +
          std::to_string(o.config.train.envs) + " environments, checkpoints in " + o.out_dir);
  TrainStreaming streaming{job, "goalreacher", o.config.task.success_distance, r.stream_fps};
  log_result(job, models::rl::train_goalreacher(o, streaming.hooks()));
  return 0;
}

int run_train_lstde(JobContext& job) {
  const auto r = read_job_request(lstde_table(), job.config(), job.data_dir());
  models::lstde::LstdeTrainOptions o;
  if (!r.schedule.config_file.empty()) o.config = models::lstde::LstdeConfig::load(r.schedule.config_file);
  apply_schedule(r.schedule, o.config.train);
  o.config.setting = models::lstde::setting_from_name(r.setting);
  o.config.mask_probability = r.mask_probability;
  o.config.prior_scenes = r.prior_scenes;
  o.config.task.rgb = true;  // the live view shows RGB
  o.config.validate();
  o.out_dir = job.job_dir();
  o.resume = r.schedule.resume;
  place_run(job, o, "lstde");
  models::configure_torch(r.schedule.threads);
  job.log("training L-sTDE (setting " + std::string(models::lstde::setting_name(o.config.setting)) + ", S and G masked in " +
          std::to_string(o.config.training_mask_probability()) + " of the episodes): " +
          std::to_string(o.config.train.total_steps()) + " steps, checkpoints in " + o.out_dir);
  TrainStreaming streaming{job, "lstde", o.config.task.success_distance, r.schedule.stream_fps};
  log_result(job, models::lstde::train_lstde(o, streaming.hooks()));
  return 0;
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
  kind.fields = job_fields(goalreacher_table());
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
  kind.fields = job_fields(lstde_table());
  kind.run = run_train_lstde;
  kind.distributed = true;
  registry.add(std::move(kind));
}

}  // namespace segnav::backend::jobs
