// The "train-downstream" job kind: one of the embodiment paper's downstream 3D tasks trained on
// datasets under DATA/downstream (generated first when missing), its encoder from the SAC
// checkpoint or from scratch, with the loss curve and the periodic val metric live; the final
// network's val metric ends the run, and the checkpoint goes to the job's folder.
#include <filesystem>

#include "backend/jobs/builtin_kinds.h"
#include "backend/jobs/job_context.h"
#include "backend/jobs/job_episodes.h"
#include "models/core/torch_runtime.h"
#include "models/downstream/downstream_experiment.h"
#include "models/downstream/downstream_training.h"

namespace segnav::backend::jobs {
namespace {

namespace dn = models::downstream;

int run_train_downstream(JobContext& job) {
  const auto& c = job.config();
  models::configure_torch(c["threads"].get<int>());
  dn::DownstreamConfig config;
  config.task = c["task"].get<std::string>();
  config.init = c["init"].get<std::string>();
  config.encoder = server_path(c["encoder"], "encoder");
  config.freeze_encoder = c["freeze_encoder"].get<bool>();
  config.steps = c["steps"].get<long long>();
  config.batch = c["batch"].get<int>();
  config.learning_rate = c["learning_rate"].get<double>();
  config.seed = static_cast<std::uint64_t>(c["seed"].get<int>());
  config.eval_every = c["eval_every"].get<int>();
  config.log_every = std::max(1, std::min<int>(config.log_every, static_cast<int>(config.steps) / 20));
  const auto task = config.task_kind();

  // The datasets: DATA/downstream/<kind>_train and _val, as the experiment lays them out.
  dn::DownstreamExperimentRequest data;
  data.data_dir = (std::filesystem::path(job.data_dir()) / "downstream").string();
  data.threads = c["threads"].get<int>();
  data.data.width = data.data.height = c["resolution"].get<int>();
  const int train_count = c["train_samples"].get<int>(), val_count = c["val_samples"].get<int>();
  data.data.pose_train = data.data.geometry_train = data.data.motion_train = train_count;
  data.data.pose_val = data.data.geometry_val = data.data.motion_val = val_count;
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
  kind.fields = {
      {"task", "enum", "depth", "downstream task", {}, {}, {"pose", "depth", "normal", "optical_flow", "scene_flow"}},
      {"init", "enum", "pretrained", "encoder initialisation", {}, {}, {"pretrained", "scratch"}},
      {"encoder", "string", "models/checkpoints/sac_pointgoal.pt", "SAC checkpoint on the server (weights and sizes)", {}, {}, {}},
      {"freeze_encoder", "boolean", false, "train the decoder only", {}, {}, {}},
      {"steps", "integer", 1500, "optimiser steps", 1, 1e9, {}},
      {"batch", "integer", 32, "samples per step", 1, 4096, {}},
      {"learning_rate", "number", 1e-3, "Adam learning rate (warm-up, then linear decay)", 0, 1, {}},
      {"eval_every", "integer", 500, "steps between validation passes (0: at the end only)", 0, 1e9, {}},
      {"resolution", "integer", 64, "image width and height of generated datasets", 16, 512, {}},
      {"train_samples", "integer", 4096, "samples of a generated training dataset", 8, 10000000, {}},
      {"val_samples", "integer", 1024, "samples of a generated val dataset", 8, 10000000, {}},
      {"threads", "integer", 2, "torch and rendering threads", 1, 64, {}},
      {"seed", "integer", 0, "seed", 0, 1000000000, {}},
  };
  kind.run = run_train_downstream;
  registry.add(std::move(kind));
}

}  // namespace segnav::backend::jobs
