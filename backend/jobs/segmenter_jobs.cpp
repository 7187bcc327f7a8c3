// The segmenter's job kinds. "train-segmenter" trains the single-frame segmenter on a segmentation
// dataset under DATA (generated first when the folder has none), reporting the loss curves and
// the periodic validation mIoU; checkpoints go to the job's folder. "eval-segmenter" measures
// mIoU on the frames of shortest-path-follower trajectories of an episode set, next to the
// colour-only floor, streaming frames with the ground-truth and predicted goal masks.
#include <chrono>
#include <filesystem>

#include "backend/jobs/frame_composer.h"
#include "backend/jobs/job_context.h"
#include "backend/jobs/job_episodes.h"
#include "backend/jobs/job_kind.h"
#include "backend/jobs/job_request.h"
#include "models/core/torch_runtime.h"
#include "models/seg/predicted_mask_agent.h"
#include "models/seg/segmenter_trainer.h"
#include "sims/render/image_io.h"

namespace segnav::backend::jobs {
namespace {

using Clock = std::chrono::steady_clock;

struct TrainSegmenterRequest {
  std::string config_file = "models/configs/segmenter.json";
  std::string dataset = "segmentation/train";
  int dataset_frames = 2000;
  std::string dataset_scenes = "train";
  std::string resume;
  long long steps = 500;
  int batch = 16, eval_every = 1000, threads = 2, seed = 0;
};

const FieldTable<TrainSegmenterRequest>& train_table() {
  using R = TrainSegmenterRequest;
  static const auto t = FieldTable<R>()
      .add("config_file", &R::config_file, "segmenter config JSON on the server (empty: defaults)").path("server")
      .add("dataset", &R::dataset, "dataset folder under DATA (`segnav dataset segmentation`)").path("data")
      .add("dataset_frames", &R::dataset_frames, "frames generated when the dataset folder has none", {16, 10000000})
      .add("dataset_scenes", &R::dataset_scenes, "scene set the generated frames come from")
      .add("resume", &R::resume, "checkpoint to continue from (empty: start fresh)").path("server")
      .add("steps", &R::steps, "optimiser steps", {1, 1e9})
      .add("batch", &R::batch, "frames per step", {1, 1024})
      .add("eval_every", &R::eval_every, "steps between validations (needs val_dataset in the config)", {1, 1e9})
      .add("threads", &R::threads, "torch and rendering threads", {1, 64})
      .add("seed", &R::seed, "seed", {0, 1000000000});
  return t;
}

// The task (task, width, height) and the episodes (job_episodes.h) are read by job_task_config
// and job_episodes.
struct EvalSegmenterRequest {
  std::string checkpoint = "models/checkpoints/segmenter.pt";
  std::string task = "objectgoal";
  EpisodeSource source;
  int width = 64, height = 64, max_frames_per_episode = 0, threads = 2;
  double stream_fps = 5.0;
  int seed = 0;
};

const FieldTable<EvalSegmenterRequest>& eval_table() {
  using R = EvalSegmenterRequest;
  static const auto t = [] {
    FieldTable<R> t;
    t.add("checkpoint", &R::checkpoint, "segmenter checkpoint on the server").path("server");
    t.choice("task", &R::task, {"objectgoal", "objectnav"}, "task");
    add_episode_source(t, &R::source)
        .add("width", &R::width, "frame width, pixels", {16, 512})
        .add("height", &R::height, "frame height, pixels", {16, 512})
        .add("max_frames_per_episode", &R::max_frames_per_episode, "frames kept per episode (0: every step)", {0, 10000})
        .add("threads", &R::threads, "worker threads", {1, 64})
        .add("stream_fps", &R::stream_fps, "frames per second streamed with their masks (0: none)", {0, 60})
        .add("seed", &R::seed, "seed of episode generation", {0, 1000000000});
    return t;
  }();
  return t;
}

int run_train_segmenter(JobContext& job) {
  const auto r = read_job_request(train_table(), job.config(), job.data_dir());
  models::seg::SegmenterTrainOptions o;
  if (!r.config_file.empty()) o.config = models::seg::SegmenterConfig::load(r.config_file);
  auto& t = o.config.train;
  t.steps = r.steps;
  t.batch = r.batch;
  t.seed = static_cast<std::uint64_t>(r.seed);
  t.dataset = r.dataset;
  t.val_dataset.clear();
  t.eval_every = std::max(1, r.eval_every);
  // At least about 20 points on the curves, however short the run.
  t.log_every = std::max(1, std::min<int>(t.log_every, static_cast<int>(t.steps) / 20));
  o.config.validate();
  o.out_dir = job.job_dir();
  o.resume = r.resume;
  models::configure_torch(r.threads);

  if (!std::filesystem::exists(std::filesystem::path(t.dataset) / "index.json")) {
    sim::dataset::SegDatasetRequest frames;
    frames.scenes = r.dataset_scenes;
    frames.count = r.dataset_frames;
    frames.width = frames.height = o.config.model.resolution;
    frames.threads = r.threads;
    frames.seed = t.seed;
    job.log("generating " + std::to_string(frames.count) + " frames over " + frames.scenes + " into " + t.dataset);
    sim::dataset::write_segmentation_dataset(frames, t.dataset, [&](int done, int total) {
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
  const auto r = read_job_request(eval_table(), job.config(), job.data_dir());
  models::configure_torch(r.threads);
  const auto& checkpoint = r.checkpoint;
  auto segmenter = models::seg::Segmenter::load(checkpoint);
  auto task = job_task_config(job.config());
  const auto dataset = job_episodes(job, task);
  job.log("rendering the follower's trajectories");
  const auto frames =
      sim::dataset::spf_trajectory_frames(task, dataset.episodes, "", r.threads, r.max_frames_per_episode);
  job.log(std::to_string(frames.size()) + " frames; segmenting with " + checkpoint);

  const double stream_fps = r.stream_fps;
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
  train.fields = job_fields(train_table());
  train.run = run_train_segmenter;
  registry.add(std::move(train));

  JobKind eval;
  eval.name = "eval-segmenter";
  eval.description = "Segmenter mIoU (6 goal categories, all 40) on shortest-path-follower trajectories, with the colour-only floor.";
  eval.fields = job_fields(eval_table());
  check_episode_source_fields(eval.fields);
  eval.run = run_eval_segmenter;
  registry.add(std::move(eval));
}

}  // namespace segnav::backend::jobs
