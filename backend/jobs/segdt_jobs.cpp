// The "train-segdt" job kind: SegDT's offline phase (behaviour cloning on teacher trajectories
// under DATA, recorded first when the folder has none) or its online phase (PPO + distillation on
// the RNN's rollouts, from an offline checkpoint), reporting the action, value and segmentation
// losses, action accuracy and goal IoU (online also the PPO loss and the training episodes' SR and
// SPL), streaming a training frame with its true and predicted goal masks, publishing the train
// DDS topic; checkpoints go to the job's folder.
#include <filesystem>

#include "backend/jobs/builtin_kinds.h"
#include "backend/jobs/frame_composer.h"
#include "backend/jobs/job_context.h"
#include "backend/jobs/run_placement.h"
#include "backend/jobs/job_episodes.h"
#include "models/core/torch_runtime.h"
#include "models/segdt/segdt_online.h"
#include "models/segdt/segdt_trainer.h"
#include "models/segdt/trajectory_recorder.h"

namespace segnav::backend::jobs {
namespace {

int run_train_segdt(JobContext& job) {
  const auto& c = job.config();
  const bool online = c["phase"].get<std::string>() == "online";
  models::segdt::SegDTTrainOptions o;
  const std::string file = server_path(c["config_file"], "config_file");
  if (!file.empty()) o.config = models::segdt::SegDTConfig::load(file);
  auto& t = o.config.train;
  t.steps = c["steps"].get<long long>();
  t.batch = c["batch"].get<int>();
  t.seed = static_cast<std::uint64_t>(c["seed"].get<int>());
  t.dataset = (std::filesystem::path(job.data_dir()) / server_path(c["dataset"], "dataset")).string();
  t.segmenter = server_path(c["segmenter"], "segmenter");
  t.val_dataset.clear();
  t.log_every = std::max(1, std::min<int>(t.log_every, static_cast<int>(t.steps)));
  auto& online_config = o.config.online;
  online_config.updates = c["updates"].get<long long>();
  online_config.init = server_path(c["init"], "init");
  online_config.teacher = server_path(c["teacher_checkpoint"], "teacher_checkpoint");
  online_config.segdt_acts = c["segdt_acts"].get<float>();
  online_config.envs = c["envs"].get<int>();
  online_config.rollout_steps = c["rollout_steps"].get<int>();
  online_config.seed = t.seed;
  online_config.log_every = 1;
  online_config.checkpoint_every = std::max(1, std::min<int>(online_config.checkpoint_every, static_cast<int>(online_config.updates)));
  o.config.validate();
  o.out_dir = job.job_dir();
  o.resume = server_path(c["resume"], "resume");
  if (online) place_run(job, o, models::segdt::kSegDTModel);
  SEGNAV_CHECK(online || o.distributed.world_size == 1, "the offline phase runs as one task; run the online phase on several");
  const int threads = c["threads"].get<int>();
  models::configure_torch(threads);

  if (!online && !std::filesystem::exists(std::filesystem::path(t.dataset) / "index.json")) {
    models::segdt::RecordRequest r;
    r.teacher = c["dataset_teacher"].get<std::string>();
    r.teacher_checkpoint = server_path(c["teacher_checkpoint"], "teacher_checkpoint");
    r.scenes = c["dataset_scenes"].get<std::string>();
    r.episodes = c["dataset_episodes"].get<int>();
    r.seed = t.seed;
    r.threads = threads;
    job.log("recording " + std::to_string(r.episodes) + " " + r.teacher + " episodes over " + r.scenes + " into " + t.dataset);
    const auto trajectories = models::segdt::record_trajectories(r, [&](int done, int total) {
      job.metric("dataset", done, {{"episodes", done}, {"total", total}});
      if (job.stop_requested()) throw Error("stopped while recording the trajectories");
    });
    sim::dataset::write_trajectory_dataset(trajectories, t.dataset,
                                           nlohmann::json{{"teacher", r.teacher}, {"scenes", r.scenes}}.dump());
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
  train.fields = {
      {"phase", "enum", "offline", "training phase", {}, {}, {"offline", "online"}},
      {"config_file", "string", "models/configs/segdt.json", "SegDT config JSON on the server (empty: defaults)", {}, {}, {}},
      {"dataset", "string", "trajectories/goalreacher", "trajectory folder under DATA (`segnav dataset trajectories`)", {}, {}, {}},
      {"dataset_teacher", "enum", "goalreacher", "teacher recorded when the folder has none", {}, {}, {"goalreacher", "spf"}},
      {"teacher_checkpoint", "string", "models/checkpoints/goalreacher.pt", "GoalReacher checkpoint of the teacher", {}, {}, {}},
      {"dataset_episodes", "integer", 200, "episodes recorded when the folder has none", 1, 1000000, {}},
      {"dataset_scenes", "string", "train", "scene set the recorded episodes come from", {}, {}, {}},
      {"segmenter", "string", "models/checkpoints/segmenter.pt", "single-frame segmenter the segmentation modules start from", {}, {}, {}},
      {"resume", "string", "", "checkpoint to continue from (empty: start fresh)", {}, {}, {}},
      {"steps", "integer", 200, "offline: optimiser steps", 1, 1e9, {}},
      {"init", "string", "models/checkpoints/segdt_offline.pt", "online: the offline SegDT checkpoint it starts from", {}, {}, {}},
      {"updates", "integer", 20, "online: updates (each one rollout of the RNN, then learning)", 1, 1e9, {}},
      {"envs", "integer", 8, "online: environments collecting side by side", 1, 256, {}},
      {"rollout_steps", "integer", 64, "online: steps per environment per rollout", 1, 4096, {}},
      {"segdt_acts", "number", 0.5, "online: fraction of environments SegDT drives (the RNN labels every step)", 0, 1, {}},
      {"batch", "integer", 8, "trajectory windows per step", 1, 1024, {}},
      {"threads", "integer", 2, "torch and rendering threads", 1, 64, {}},
      {"seed", "integer", 0, "seed", 0, 1000000000, {}},
  };
  train.run = run_train_segdt;
  train.distributed = true;  // the online phase's DD-PPO ranks
  train.complete = [](nlohmann::json& config, const std::string&) {
    if (config["phase"] != "online" && config["nodes"].get<long long>() * config["tasks_per_node"].get<long long>() > 1)
      throw ConfigError("config.tasks_per_node", "the offline phase runs as one task; the online phase runs on several");
  };
  registry.add(std::move(train));
}

}  // namespace segnav::backend::jobs
