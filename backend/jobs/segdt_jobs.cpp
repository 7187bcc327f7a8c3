// The "train-segdt" job kind: SegDT's offline phase (behaviour cloning on teacher trajectories
// under DATA, recorded first when the folder has none) or its online phase (PPO + distillation on
// the RNN's rollouts, from an offline checkpoint), reporting the action, value and segmentation
// losses, action accuracy and goal IoU (online also the PPO loss and the training episodes' SR and
// SPL), streaming a training frame with its true and predicted goal masks, publishing the train
// DDS topic; checkpoints go to the job's folder.
#include <filesystem>

#include "backend/jobs/frame_composer.h"
#include "backend/jobs/job_context.h"
#include "backend/jobs/job_episodes.h"
#include "backend/jobs/job_kind.h"
#include "backend/jobs/job_request.h"
#include "backend/jobs/run_placement.h"
#include "models/core/torch_runtime.h"
#include "models/segdt/segdt_online.h"
#include "models/segdt/segdt_trainer.h"
#include "models/segdt/trajectory_recorder.h"

namespace segnav::backend::jobs {
namespace {

struct TrainSegDTRequest {
  std::string phase = "offline";
  std::string config_file = "models/configs/segdt.json";
  std::string dataset = "trajectories/goalreacher";
  std::string dataset_teacher = "goalreacher";
  std::string teacher_checkpoint = "models/checkpoints/goalreacher.pt";
  int dataset_episodes = 200;
  std::string dataset_scenes = "train";
  std::string segmenter = "models/checkpoints/segmenter.pt";
  std::string resume;
  long long steps = 200;
  std::string init = "models/checkpoints/segdt_offline.pt";
  long long updates = 20;
  int envs = 8, rollout_steps = 64;
  float segdt_acts = 0.5f;
  int batch = 8, threads = 2, seed = 0;
};

const FieldTable<TrainSegDTRequest>& segdt_table() {
  using R = TrainSegDTRequest;
  static const auto t = FieldTable<R>()
      .choice("phase", &R::phase, {"offline", "online"}, "training phase")
      .add("config_file", &R::config_file, "SegDT config JSON on the server (empty: defaults)").path("server")
      .add("dataset", &R::dataset, "trajectory folder under DATA (`segnav dataset trajectories`)").path("data")
      .choice("dataset_teacher", &R::dataset_teacher, {"goalreacher", "spf"}, "teacher recorded when the folder has none")
      .add("teacher_checkpoint", &R::teacher_checkpoint, "GoalReacher checkpoint of the teacher").path("server")
      .add("dataset_episodes", &R::dataset_episodes, "episodes recorded when the folder has none", {1, 1000000})
      .add("dataset_scenes", &R::dataset_scenes, "scene set the recorded episodes come from")
      .add("segmenter", &R::segmenter, "single-frame segmenter the segmentation modules start from").path("server")
      .add("resume", &R::resume, "checkpoint to continue from (empty: start fresh)").path("server")
      .add("steps", &R::steps, "offline: optimiser steps", {1, 1e9})
      .add("init", &R::init, "online: the offline SegDT checkpoint it starts from").path("server")
      .add("updates", &R::updates, "online: updates (each one rollout of the RNN, then learning)", {1, 1e9})
      .add("envs", &R::envs, "online: environments collecting side by side", {1, 256})
      .add("rollout_steps", &R::rollout_steps, "online: steps per environment per rollout", {1, 4096})
      .add("segdt_acts", &R::segdt_acts, "online: fraction of environments SegDT drives (the RNN labels every step)", {0, 1})
      .add("batch", &R::batch, "trajectory windows per step", {1, 1024})
      .add("threads", &R::threads, "torch and rendering threads", {1, 64})
      .add("seed", &R::seed, "seed", {0, 1000000000});
  return t;
}

int run_train_segdt(JobContext& job) {
  const auto r = read_job_request(segdt_table(), job.config(), job.data_dir());
  const bool online = r.phase == "online";
  models::segdt::SegDTTrainOptions o;
  if (!r.config_file.empty()) o.config = models::segdt::SegDTConfig::load(r.config_file);
  auto& t = o.config.train;
  t.steps = r.steps;
  t.batch = r.batch;
  t.seed = static_cast<std::uint64_t>(r.seed);
  t.dataset = r.dataset;
  t.segmenter = r.segmenter;
  t.val_dataset.clear();
  t.log_every = std::max(1, std::min<int>(t.log_every, static_cast<int>(t.steps)));
  auto& online_config = o.config.online;
  online_config.updates = r.updates;
  online_config.init = r.init;
  online_config.teacher = r.teacher_checkpoint;
  online_config.segdt_acts = r.segdt_acts;
  online_config.envs = r.envs;
  online_config.rollout_steps = r.rollout_steps;
  online_config.seed = t.seed;
  online_config.log_every = 1;
  online_config.checkpoint_every = std::max(1, std::min<int>(online_config.checkpoint_every, static_cast<int>(online_config.updates)));
  o.config.validate();
  o.out_dir = job.job_dir();
  o.resume = r.resume;
  if (online) place_run(job, o, models::segdt::kSegDTModel);
  SEGNAV_CHECK(online || o.distributed.world_size == 1, "the offline phase runs as one task; run the online phase on several");
  models::configure_torch(r.threads);

  if (!online && !std::filesystem::exists(std::filesystem::path(t.dataset) / "index.json")) {
    models::segdt::RecordRequest record;
    record.teacher = r.dataset_teacher;
    record.teacher_checkpoint = r.teacher_checkpoint;
    record.scenes = r.dataset_scenes;
    record.episodes = r.dataset_episodes;
    record.seed = t.seed;
    record.threads = r.threads;
    job.log("recording " + std::to_string(record.episodes) + " " + record.teacher + " episodes over " + record.scenes +
            " into " + t.dataset);
    const auto trajectories = models::segdt::record_trajectories(record, [&](int done, int total) {
      job.metric("dataset", done, {{"episodes", done}, {"total", total}});
      if (job.stop_requested()) throw Error("stopped while recording the trajectories");
    });
    sim::dataset::write_trajectory_dataset(trajectories, t.dataset,
                                           nlohmann::json{{"teacher", record.teacher}, {"scenes", record.scenes}}.dump());
  }
  if (online)
    job.log("training SegDT online: " + std::to_string(online_config.updates) + " updates from " + online_config.init +
            " on the rollouts of " + online_config.teacher + ", checkpoints in " + o.out_dir);
  else
    job.log("training SegDT offline: " + std::to_string(t.steps) + " steps of " + std::to_string(t.batch) +
            " trajectories from " + t.dataset + ", checkpoints in " + o.out_dir);
  FrameComposer composer;
  models::segdt::SegDTHooks hooks;
  hooks.on_progress = [&](const models::segdt::SegDTProgress& p) {
    auto values = p.to_json();
    values.erase("validation");
    job.metric("train", p.step, values);
    if (auto* tel = job.telemetry())
      tel->train({p.step, p.action_loss, p.value_loss, 0, p.loss, p.learning_rate, p.steps_per_s});
  };
  hooks.on_preview = [&](const models::segdt::SegDTPreview& p) {
    nlohmann::json header = {{"step", p.step}, {"goal", p.goal}, {"width", p.width}, {"height", p.height}};
    auto send = [&](const char* stream, const std::vector<std::uint8_t>* mask, const cv::Scalar& tint) {
      job.frame(stream, header,
                composer.encode(stream, FrameComposer::mask_overlay(p.rgb.data(), mask ? mask->data() : nullptr, p.width,
                                                                    p.height, tint)).jpeg);
    };
    send("rgb", nullptr, {});
    send("goal_mask", &p.truth, FrameComposer::kGroundTruthTint);
    if (p.iou >= 0) header["iou"] = p.iou;
    send("predicted_mask", &p.predicted, FrameComposer::kPredictedTint);
  };
  hooks.should_stop = [&] { return job.stop_requested(); };
  hooks.on_checkpoint = [&](const std::string& path, const models::segdt::SegDTProgress& p) {
    auto values = p.to_json();
    if (values["validation"].is_null()) values.erase("validation");
    job.checkpoint("segdt", path, p.step, values);
  };
  const auto result = online ? models::segdt::train_segdt_online(o, hooks) : models::segdt::train_segdt_offline(o, hooks);
  job.log("trained " + std::to_string(result.step) + (online ? " updates in " : " steps in ") + std::to_string(static_cast<int>(result.seconds)) +
          " s; checkpoint " + result.checkpoint);
  return 0;
}

}  // namespace

void register_segdt_jobs(JobKindRegistry& registry) {
  JobKind train;
  train.name = "train-segdt";
  train.description =
      "Train SegDT offline (behaviour cloning on teacher trajectories, recorded when missing, from the segmenter's "
      "frozen backbone) or online (PPO + distillation on the GoalReacher RNN's rollouts, from an offline checkpoint).";
  train.charts = {"optimiser steps",
                  {{"Losses", {"loss", "action_loss", "value_loss", "segmentation_loss", "ppo_loss", "rnn_policy_loss"}, true, ""},
                   {"Quality", {"success", "spl", "goal_iou", "action_accuracy", "rnn_success", "rnn_spl"}, false,
                    "online: SegDT's own environments; rnn_*: the teacher's"},
                   {"Optimisation", {"learning_rate"}, false, ""},
                   {"Throughput", {"steps_per_s"}, false, ""}},
                  {"step", "total_steps", "env_steps", "episodes", "rnn_episodes", "elapsed_s", "eta_s", "phase"}};
  train.fields = job_fields(segdt_table());
  train.run = run_train_segdt;
  train.distributed = true;  // the online phase's DD-PPO ranks
  train.complete = [](nlohmann::json& config, const std::string&) {
    if (config["phase"] != "online" && config["nodes"].get<long long>() * config["tasks_per_node"].get<long long>() > 1)
      throw ConfigError("config.tasks_per_node", "the offline phase runs as one task; the online phase runs on several");
  };
  registry.add(std::move(train));
}

}  // namespace segnav::backend::jobs
