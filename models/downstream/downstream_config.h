// The downstream 3D tasks of the embodiment paper (Sec. 4.1, Table 3): which task, how its encoder
// starts (the SAC PointGoal encoder or from scratch), and the training schedule both share.
#pragma once

#include <cstdint>
#include <nlohmann/json.hpp>
#include <string>

#include "sims/core/fields.h"
#include "sims/dataset/downstream_data.h"

namespace segnav::models::downstream {

enum class Task { kPose, kDepth, kNormal, kOpticalFlow, kSceneFlow };
inline constexpr Task kAllTasks[] = {Task::kPose, Task::kDepth, Task::kNormal, Task::kOpticalFlow, Task::kSceneFlow};

Task task_from_string(const std::string& name);  // pose | depth | normal | optical_flow | scene_flow
const char* task_name(Task task);
// Optical and scene flow: the tasks that read a clip.
inline bool is_flow_task(Task task) { return task == Task::kOpticalFlow || task == Task::kSceneFlow; }
// The dataset kind a task reads (depth and normals share frames, the flows share clips).
sim::dataset::DownstreamKind dataset_kind(Task task);

// The paper's metric of each task (Table 3) and which way is better.
struct TaskMetric {
  const char* name;         // "top1_accuracy", "abs_rel", "mean_angle_deg", "epe", "epe_3d"
  const char* description;  // "top-1 accuracy"
  bool higher_is_better;
};
TaskMetric task_metric(Task task);

struct DownstreamConfig {
  std::string task = "depth";
  // "pretrained": the ResNet starts from the SAC checkpoint's encoder; "scratch": the same
  // architecture, randomly initialised. Both train with the same schedule.
  std::string init = "pretrained";
  // The SAC checkpoint (training, exported policy or exported encoder): the encoder's weights for
  // "pretrained" and its sizes (base channels, groups) for both.
  std::string encoder = "models/checkpoints/sac_pointgoal.pt";
  // true: only the head trains, over the encoder as a fixed feature extractor (with init scratch:
  // over fixed random features, the usual floor of such a probe).
  bool freeze_encoder = false;
  int fpn_channels = 32;        // FPN width (Lin et al. 2017 use 256; scaled to 64 x 64 frames)
  int pose_hidden = 256;        // the pose classifier's MLP width
  // The flows' Conv3D kernel is 3 x k x k: k = 1 is the paper's 3 x 1 x 1 (time only); an odd k > 1
  // lets it compare neighbouring positions across frames.
  int temporal_spatial_kernel = 1;
  // How the flows see their clip. "late", the paper's (Sec. 3.5): each frame through the ResNet and
  // the FPN, then the Conv3D over time. "early": the clip's frames stacked along the channels into
  // the ResNet's first convolution (pretrained, its filters are inflated over the frames, each
  // divided by the frame count, as I3D inflates 2D filters, Carreira & Zisserman 2017), then the
  // FPN on the one map; there is no Conv3D.
  std::string flow_fusion = "late";
  long long steps = 1500;
  // The flows' own step count (0: steps): their clips teach motion more slowly than a frame
  // teaches depth (Table 3's scene flow leaves the floor only with more steps and clips).
  long long flow_steps = 0;
  int batch = 32;
  double learning_rate = 1e-3;  // Adam; linear warm-up over the first 5 % of the steps, then linear decay to zero
  // The encoder's own learning rate when fine-tuned (0: learning_rate), on the same schedule.
  double encoder_learning_rate = 0.0;
  double weight_decay = 0.0;
  int log_every = 50;
  int eval_every = 500;         // steps between validation passes on the curve (0: at the end only)
  int eval_samples = 256;       // validation samples of the periodic passes (the final pass uses all)
  std::uint64_t seed = 0;
  std::string train_data;       // dataset folders (`segnav dataset downstream`)
  std::string val_data;
  // Optional: the final network is also measured once on this dataset (the test scenes' data of
  // the experiment's test table); nothing during training reads it.
  std::string test_data;

  Task task_kind() const { return task_from_string(task); }
  bool is_flow() const { return is_flow_task(task_kind()); }
  long long total_steps() const { return is_flow() && flow_steps > 0 ? flow_steps : steps; }
  bool pretrained() const { return init == "pretrained"; }
  void validate() const;  // throws segnav::Error naming the bad field
  nlohmann::json to_json() const;
  static DownstreamConfig from_json(const nlohmann::json& json);
  static DownstreamConfig load(const std::string& path);
  static nlohmann::json schema();
  // The fields' table (sims/core/fields.h): the command line's flags come from it.
  static const FieldTable<DownstreamConfig>& fields();
};

}  // namespace segnav::models::downstream
