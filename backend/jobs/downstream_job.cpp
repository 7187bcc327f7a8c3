// The "train-downstream" job kind: one of the embodiment paper's downstream 3D tasks trained on
// datasets under DATA/downstream (generated first when missing), its encoder from the SAC
// checkpoint or from scratch, with the loss curve and the periodic val metric live; the final
// network's val metric ends the run, and the checkpoint goes to the job's folder.
#include <filesystem>

#include "backend/jobs/job_context.h"
#include "backend/jobs/job_kind.h"
#include "backend/jobs/job_request.h"
#include "models/core/torch_runtime.h"
#include "models/downstream/downstream_experiment.h"
#include "models/downstream/downstream_training.h"

namespace segnav::backend::jobs {
namespace {

namespace dn = models::downstream;

struct TrainDownstreamRequest {
  std::string task = "depth", init = "pretrained", encoder = "models/checkpoints/sac_pointgoal.pt";
  bool freeze_encoder = false;
  long long steps = 1500;
  int batch = 32;
  double learning_rate = 1e-3;
  int eval_every = 500, resolution = 64, train_samples = 4096, val_samples = 1024, threads = 2, seed = 0;
};

const FieldTable<TrainDownstreamRequest>& downstream_table() {
  using R = TrainDownstreamRequest;
  static const auto t = FieldTable<R>()
      .choice("task", &R::task, {"pose", "depth", "normal", "optical_flow", "scene_flow"}, "downstream task")
      .choice("init", &R::init, {"pretrained", "scratch"}, "encoder initialisation")
      .add("encoder", &R::encoder, "SAC checkpoint on the server (weights and sizes)").path("server")
      .add("freeze_encoder", &R::freeze_encoder, "train the decoder only")
      .add("steps", &R::steps, "optimiser steps", {1, 1e9})
      .add("batch", &R::batch, "samples per step", {1, 4096})
      .add("learning_rate", &R::learning_rate, "Adam learning rate (warm-up, then linear decay)", {0, 1})
      .add("eval_every", &R::eval_every, "steps between validation passes (0: at the end only)", {0, 1e9})
      .add("resolution", &R::resolution, "image width and height of generated datasets", {16, 512})
      .add("train_samples", &R::train_samples, "samples of a generated training dataset", {8, 10000000})
      .add("val_samples", &R::val_samples, "samples of a generated val dataset", {8, 10000000})
      .add("threads", &R::threads, "torch and rendering threads", {1, 64})
      .add("seed", &R::seed, "seed", {0, 1000000000});
  return t;
}

int run_train_downstream(JobContext& job) {
  const auto r = read_job_request(downstream_table(), job.config(), job.data_dir());
  models::configure_torch(r.threads);
  dn::DownstreamConfig config;
  config.task = r.task;
  config.init = r.init;
  config.encoder = r.encoder;
  config.freeze_encoder = r.freeze_encoder;
  config.steps = r.steps;
  config.batch = r.batch;
  config.learning_rate = r.learning_rate;
  config.seed = static_cast<std::uint64_t>(r.seed);
  config.eval_every = r.eval_every;
  config.log_every = std::max(1, std::min<int>(config.log_every, static_cast<int>(config.steps) / 20));
  const auto task = config.task_kind();

  // The datasets: DATA/downstream/<kind>_train and _val, as the experiment lays them out.
  dn::DownstreamExperimentRequest data;
  data.data_dir = (std::filesystem::path(job.data_dir()) / "downstream").string();
  data.threads = r.threads;
  data.data.width = data.data.height = r.resolution;
  data.data.pose_train = data.data.geometry_train = data.data.motion_train = r.train_samples;
  data.data.pose_val = data.data.geometry_val = data.data.motion_val = r.val_samples;
  const auto log = [&](const std::string& line) { job.log(line); };
  config.train_data = dn::ensure_downstream_dataset(data, dn::dataset_kind(task), "train", log);
  config.val_data = dn::ensure_downstream_dataset(data, dn::dataset_kind(task), "val", log);
  config.validate();

  const auto metric = dn::task_metric(task);
  job.log("training " + config.task + " (" + config.init + " encoder from " + config.encoder + "): " +
          std::to_string(config.steps) + " steps of " + std::to_string(config.batch));
  dn::DownstreamHooks hooks;
  hooks.on_progress = [&](const dn::DownstreamProgress& p) {
    auto values = p.to_json();
    if (p.val_metric) values[std::string("val_") + metric.name] = *p.val_metric;
    values.erase("val_metric");
    job.metric("train", p.step, values);
    if (auto* tel = job.telemetry()) tel->train({p.step, 0, 0, 0, p.loss, p.learning_rate, p.samples_per_s});
  };
  hooks.should_stop = [&] { return job.stop_requested(); };
  const std::string checkpoint = (std::filesystem::path(job.job_dir()) / "downstream.pt").string();
  const auto result = dn::train_downstream(config, checkpoint, models::parse_device("cpu"), hooks);
  const nlohmann::json summary = {{"task", config.task}, {"init", config.init}, {metric.name, result.metric},
                                  {"val_samples", result.val_samples}, {"steps", result.steps},
                                  {"train_seconds", result.train_seconds}};
  job.metric("summary", result.steps, summary);
  job.checkpoint("downstream", checkpoint, result.steps, summary);
  job.log("val " + std::string(metric.name) + " " + std::to_string(result.metric) + " over " +
          std::to_string(result.val_samples) + " samples");
  return 0;
}

}  // namespace

void register_train_downstream_job(JobKindRegistry& registry) {
  JobKind kind;
  kind.name = "train-downstream";
  kind.description =
      "Train one of the embodiment paper's downstream 3D tasks (pose, depth, normals, optical or scene flow) on the "
      "SAC PointGoal encoder or from scratch; datasets under DATA/downstream are generated when missing.";
  kind.charts = {"optimiser steps",
                 {{"Loss", {"loss", "loss_average"}, true, ""},
                  {"Validation", {"val_top1_accuracy", "val_abs_rel", "val_mean_angle_deg", "val_epe", "val_epe_3d"}, false,
                   "val scenes' dataset (periodic passes: a subset; the last point: all of it)"},
                  {"Optimisation", {"learning_rate"}, false, ""},
                  {"Throughput", {"samples_per_s"}, false, ""}},
                 {"step", "total_steps", "elapsed_s"}};
  kind.fields = job_fields(downstream_table());
  kind.run = run_train_downstream;
  registry.add(std::move(kind));
}

}  // namespace segnav::backend::jobs
