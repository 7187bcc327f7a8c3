// The segmenter's job kinds. "train-segmenter" trains the single-frame segmenter on a segmentation
// dataset under DATA (generated first when the folder has none), reporting the loss curves and
// the periodic validation mIoU; checkpoints go to the job's folder. "eval-segmenter" measures
// mIoU on the frames of shortest-path-follower trajectories of an episode set, next to the
// colour-only floor, streaming frames with the ground-truth and predicted goal masks.
#include <chrono>
#include <filesystem>

#include "backend/jobs/builtin_kinds.h"
#include "backend/jobs/frame_composer.h"
#include "backend/jobs/job_context.h"
#include "backend/jobs/job_episodes.h"
#include "models/core/torch_runtime.h"
#include "models/seg/predicted_mask_agent.h"
#include "models/seg/segmenter_trainer.h"
#include "sims/render/image_io.h"

namespace segnav::backend::jobs {
namespace {

using Clock = std::chrono::steady_clock;

int run_train_segmenter(JobContext& job) {
  const auto& c = job.config();
  models::seg::SegmenterTrainOptions o;
  const std::string file = server_path(c["config_file"], "config_file");
  if (!file.empty()) o.config = models::seg::SegmenterConfig::load(file);
  auto& t = o.config.train;
  t.steps = c["steps"].get<long long>();
  t.batch = c["batch"].get<int>();
  t.seed = static_cast<std::uint64_t>(c["seed"].get<int>());
  t.dataset = (std::filesystem::path(job.data_dir()) / server_path(c["dataset"], "dataset")).string();
  t.val_dataset.clear();
  t.eval_every = std::max(1, c["eval_every"].get<int>());
  // At least about 20 points on the curves, however short the run.
  t.log_every = std::max(1, std::min<int>(t.log_every, static_cast<int>(t.steps) / 20));
  o.config.validate();
  o.out_dir = job.job_dir();
  o.resume = server_path(c["resume"], "resume");
  models::configure_torch(c["threads"].get<int>());

  if (!std::filesystem::exists(std::filesystem::path(t.dataset) / "index.json")) {
    sim::dataset::SegDatasetRequest r;
    r.scenes = c["dataset_scenes"].get<std::string>();
    r.count = c["dataset_frames"].get<int>();
    r.width = r.height = o.config.model.resolution;
    r.threads = c["threads"].get<int>();
    r.seed = t.seed;
    job.log("generating " + std::to_string(r.count) + " frames over " + r.scenes + " into " + t.dataset);
    sim::dataset::write_segmentation_dataset(r, t.dataset, [&](int done, int total) {
      job.metric("dataset", done, {{"frames", done}, {"total", total}});
      if (job.stop_requested()) throw Error("stopped while generating the dataset");
    });
  }
  job.log("training the segmenter: " + std::to_string(t.steps) + " steps of " + std::to_string(t.batch) +
          " frames from " + t.dataset + ", checkpoints in " + o.out_dir);
  models::seg::SegmenterHooks hooks;
  hooks.on_progress = [&](const models::seg::SegmenterProgress& p) {
    auto values = p.to_json();
    values.erase("validation");
    job.metric("train", p.step, values);
    // The train topic has policy-loss fields; a segmenter fills the total loss, rate and throughput.
    if (auto* tel = job.telemetry()) tel->train({p.step, 0, 0, 0, p.loss, p.learning_rate, p.images_per_s});
  };
  hooks.should_stop = [&] { return job.stop_requested(); };
  hooks.on_checkpoint = [&](const std::string& path, const models::seg::SegmenterProgress& p) {
    auto values = p.to_json();
    if (values["validation"].is_null()) values.erase("validation");
    job.checkpoint("segmenter", path, p.step, values);
  };
  const auto result = models::seg::train_segmenter(o, hooks);
  job.log("trained " + std::to_string(result.step) + " steps in " + std::to_string(static_cast<int>(result.seconds)) +
          " s; checkpoint " + result.checkpoint);
  return 0;
}

int run_eval_segmenter(JobContext& job) {
  const auto& c = job.config();
  models::configure_torch(c["threads"].get<int>());
  const auto checkpoint = server_path(c["checkpoint"], "checkpoint");
  auto segmenter = models::seg::Segmenter::load(checkpoint);
  auto task = job_task_config(c);
  const auto dataset = job_episodes(job, task);
  job.log("rendering the follower's trajectories");
  const auto frames = sim::dataset::spf_trajectory_frames(task, dataset.episodes, "", c["threads"].get<int>(),
                                                          c["max_frames_per_episode"].get<int>());
  job.log(std::to_string(frames.size()) + " frames; segmenting with " + checkpoint);

  const double stream_fps = c["stream_fps"].get<double>();
  FrameComposer composer;
  auto next_frame = Clock::now();
  long long index = 0;
  auto on_frame = [&](const sim::dataset::SegFrame& f, const std::uint8_t* predicted) {
    ++index;
    const auto now = Clock::now();
    if (stream_fps <= 0 || now < next_frame || f.goal_category < 0) return;
    next_frame = now + std::chrono::microseconds(static_cast<long long>(1e6 / stream_fps));
    const std::size_t n = f.semantic.size();
    const auto truth = models::seg::category_mask(f.semantic.data(), n, f.goal_category);
    const auto guess = models::seg::category_mask(predicted, n, f.goal_category);
    const double iou = models::seg::mask_iou(guess.data(), truth.data(), n);
    nlohmann::json header = {{"step", index}, {"scene", f.scene_id},
                             {"goal", std::string(sim::category_info(static_cast<sim::CategoryId>(f.goal_category)).name)},
                             {"width", f.width}, {"height", f.height}};
    auto send = [&](const char* stream, const std::uint8_t* mask, const cv::Scalar& tint) {
      job.frame(stream, header,
                composer.encode(stream, FrameComposer::mask_overlay(f.rgb.data(), mask, f.width, f.height, tint)).jpeg);
    };
    send("rgb", nullptr, {});
    send("goal_mask", truth.data(), FrameComposer::kGroundTruthTint);
    if (iou >= 0) header["iou"] = iou;
    send("baseline_mask", guess.data(), FrameComposer::kBaselineTint);
    if (job.stop_requested()) throw Error("stopped");
  };
  auto result = models::seg::evaluate_segmenter(*segmenter, frames, 32, [&](int done, int total) {
    job.metric("progress", done, {{"frames", done}, {"total", total}});
  }, on_frame);
  const auto& seg = result["segmenter"];
  const auto& colour = result["colour_baseline"];
  nlohmann::json summary = {{"miou_goal", seg["miou_goal"]}, {"miou_all", seg["miou_all"]},
                            {"pixel_accuracy", seg["pixel_accuracy"]}, {"frames", result["frames"]},
                            {"ms_per_frame", result["ms_per_frame"]}};
  if (colour.is_object()) {
    summary["colour_miou_goal"] = colour["miou_goal"];
    summary["colour_miou_all"] = colour["miou_all"];
  }
  job.metric("summary", static_cast<std::int64_t>(frames.size()), summary);
  job.metric("segmentation", static_cast<std::int64_t>(frames.size()), result);
  job.log("mIoU goal " + seg["miou_goal"].dump() + ", all " + seg["miou_all"].dump() + " (colour-only floor: goal " +
          (colour.is_object() ? colour["miou_goal"].dump() : std::string("n/a")) + ")");
  return 0;
}

}  // namespace

void register_segmenter_jobs(JobKindRegistry& registry) {
  JobKind train;
  train.name = "train-segmenter";
  train.description = "Train the single-frame Mask2Former-style segmenter on rendered frames (generated when missing).";
  train.charts = {"optimiser steps",
                  {{"Losses", {"loss", "loss_average", "class_loss", "mask_loss", "dice_loss"}, true, ""},
                   {"Optimisation", {"learning_rate"}, false, ""},
                   {"Throughput", {"images_per_s"}, false, ""}},
                  {"step", "total_steps", "elapsed_s", "eta_s"}};
  train.fields = {
      {"config_file", "string", "models/configs/segmenter.json", "segmenter config JSON on the server (empty: defaults)", {}, {}, {}},
      {"dataset", "string", "segmentation/train", "dataset folder under DATA (`segnav dataset segmentation`)", {}, {}, {}},
      {"dataset_frames", "integer", 2000, "frames generated when the dataset folder has none", 16, 10000000, {}},
      {"dataset_scenes", "string", "train", "scene set the generated frames come from", {}, {}, {}},
      {"resume", "string", "", "checkpoint to continue from (empty: start fresh)", {}, {}, {}},
      {"steps", "integer", 500, "optimiser steps", 1, 1e9, {}},
      {"batch", "integer", 16, "frames per step", 1, 1024, {}},
      {"eval_every", "integer", 1000, "steps between validations (needs val_dataset in the config)", 1, 1e9, {}},
      {"threads", "integer", 2, "torch and rendering threads", 1, 64, {}},
      {"seed", "integer", 0, "seed", 0, 1000000000, {}},
  };
  train.run = run_train_segmenter;
  registry.add(std::move(train));

  JobKind eval;
  eval.name = "eval-segmenter";
  eval.description = "Segmenter mIoU (6 goal categories, all 40) on shortest-path-follower trajectories, with the colour-only floor.";
  eval.fields = {
      {"checkpoint", "string", "models/checkpoints/segmenter.pt", "segmenter checkpoint on the server", {}, {}, {}},
      {"task", "enum", "objectgoal", "task", {}, {}, {"objectgoal", "objectnav"}},
      {"width", "integer", 64, "frame width, pixels", 16, 512, {}},
      {"height", "integer", 64, "frame height, pixels", 16, 512, {}},
      {"max_frames_per_episode", "integer", 0, "frames kept per episode (0: every step)", 0, 10000, {}},
      {"threads", "integer", 2, "worker threads", 1, 64, {}},
      {"stream_fps", "number", 5.0, "frames per second streamed with their masks (0: none)", 0, 60, {}},
      {"seed", "integer", 0, "seed of episode generation", 0, 1000000000, {}},
  };
  add_episode_source_fields(eval.fields);
  eval.run = run_eval_segmenter;
  registry.add(std::move(eval));
}

}  // namespace segnav::backend::jobs
