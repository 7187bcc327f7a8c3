#include "models/downstream/downstream_config.h"

#include "sims/core/config_file.h"
#include "sims/core/check.h"
#include "sims/core/fields.h"

namespace segnav::models::downstream {

namespace {

struct TaskRow {
  Task task;
  const char* name;
  sim::dataset::DownstreamKind kind;
  TaskMetric metric;
};

// The embodiment paper, Table 3: its five tasks and their metrics.
constexpr TaskRow kTasks[] = {
    {Task::kPose, "pose", sim::dataset::DownstreamKind::kPose, {"top1_accuracy", "top-1 accuracy", true}},
    {Task::kDepth, "depth", sim::dataset::DownstreamKind::kGeometry, {"abs_rel", "absolute relative difference", false}},
    {Task::kNormal, "normal", sim::dataset::DownstreamKind::kGeometry, {"mean_angle_deg", "mean angle distance (degrees)", false}},
    {Task::kOpticalFlow, "optical_flow", sim::dataset::DownstreamKind::kMotion, {"epe", "end-point error (NDC)", false}},
    {Task::kSceneFlow, "scene_flow", sim::dataset::DownstreamKind::kMotion, {"epe_3d", "3D end-point error (m)", false}},
};

const TaskRow& row(Task task) {
  for (const auto& r : kTasks)
    if (r.task == task) return r;
  throw Error("unknown downstream task");
}

}  // namespace

const FieldTable<DownstreamConfig>& DownstreamConfig::fields() {
  using R = FieldTable<DownstreamConfig>::Range;
  static const FieldTable<DownstreamConfig> table = [] {
    FieldTable<DownstreamConfig> t;
    t.add("task", &DownstreamConfig::task, "pose | depth | normal | optical_flow | scene_flow")
        .add("init", &DownstreamConfig::init, "pretrained (the SAC encoder) | scratch")
        .add("encoder", &DownstreamConfig::encoder, "SAC checkpoint: the encoder's weights and sizes")
        .add("freeze_encoder", &DownstreamConfig::freeze_encoder, "train the decoder only")
        .add("fpn_channels", &DownstreamConfig::fpn_channels, "FPN width", R{1, 1024})
        .add("pose_hidden", &DownstreamConfig::pose_hidden, "pose classifier MLP width", R{1, 8192})
        .add("temporal_spatial_kernel", &DownstreamConfig::temporal_spatial_kernel,
             "flows: the Conv3D kernel is 3 x k x k (1: the paper's 3 x 1 x 1)", R{1, 7})
        .choice("flow_fusion", &DownstreamConfig::flow_fusion, {"late", "early"},
                "flows: late, the paper's (each frame through the encoder, then a Conv3D over time), or early "
                "(the frames stacked along the channels before the encoder)")
        .add("steps", &DownstreamConfig::steps, "optimiser steps", R{1, 1e9})
        .add("flow_steps", &DownstreamConfig::flow_steps, "the flows' optimiser steps (0: steps)", R{0, 1e9})
        .add("batch", &DownstreamConfig::batch, "samples per step", R{1, 4096})
        .add("learning_rate", &DownstreamConfig::learning_rate, "Adam learning rate (warm-up, then linear decay)", R{0, 1})
        .add("encoder_learning_rate", &DownstreamConfig::encoder_learning_rate,
             "the fine-tuned encoder's learning rate (0: learning_rate)", R{0, 1})
        .add("weight_decay", &DownstreamConfig::weight_decay, "Adam weight decay", R{0, 1})
        .add("log_every", &DownstreamConfig::log_every, "steps between curve rows", R{1, 1e9})
        .add("eval_every", &DownstreamConfig::eval_every, "steps between validation passes (0: at the end only)", R{0, 1e9})
        .add("eval_samples", &DownstreamConfig::eval_samples, "validation samples of the periodic passes", R{1, 1e9})
        .add("seed", &DownstreamConfig::seed, "seed of initialisation and sampling")
        .add("train_data", &DownstreamConfig::train_data, "training dataset folder")
        .add("val_data", &DownstreamConfig::val_data, "validation dataset folder")
        .add("test_data", &DownstreamConfig::test_data,
             "optional test dataset folder: the final network is also measured on it, once");
    return t;
  }();
  return table;
}

Task task_from_string(const std::string& name) {
  for (const auto& r : kTasks)
    if (name == r.name) return r.task;
  throw Error("unknown downstream task '" + name + "' (pose, depth, normal, optical_flow or scene_flow)");
}

const char* task_name(Task task) { return row(task).name; }
sim::dataset::DownstreamKind dataset_kind(Task task) { return row(task).kind; }
TaskMetric task_metric(Task task) { return row(task).metric; }

void DownstreamConfig::validate() const {
  task_from_string(task);
  SEGNAV_CHECK(init == "pretrained" || init == "scratch", "init: 'pretrained' or 'scratch', not '" + init + "'");
  SEGNAV_CHECK(temporal_spatial_kernel % 2 == 1, "temporal_spatial_kernel: an odd size (1, 3, 5 or 7), not " +
                                                     std::to_string(temporal_spatial_kernel));
  SEGNAV_CHECK(flow_fusion == "late" || flow_fusion == "early", "flow_fusion: 'late' or 'early', not '" + flow_fusion + "'");
  SEGNAV_CHECK(!encoder.empty(), "encoder: a SAC checkpoint is needed (its sizes, and its weights when pretrained)");
}

nlohmann::json DownstreamConfig::to_json() const { return fields().write(*this); }

DownstreamConfig DownstreamConfig::from_json(const nlohmann::json& json) {
  DownstreamConfig c;
  fields().read(json, c, "");
  c.validate();
  return c;
}

DownstreamConfig DownstreamConfig::load(const std::string& path) {
  return load_config_file<DownstreamConfig>(path, "downstream");
}

nlohmann::json DownstreamConfig::schema() { return fields().schema(DownstreamConfig{}); }

}  // namespace segnav::models::downstream
