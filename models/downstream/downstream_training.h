// Training and evaluating one downstream task (the embodiment paper, Sec. 3.5 and 4.1): the
// losses (cross-entropy for the pose classes, L1 for depth and both flows, cosine for normals),
// the metrics of Table 3 over the valid pixels of a whole split, and the training loop.
#pragma once

#include <functional>
#include <optional>
#include <string>

#include <torch/torch.h>

#include "models/downstream/downstream_config.h"
#include "models/downstream/downstream_networks.h"
#include "sims/dataset/downstream_data.h"

namespace segnav::models::downstream {

// A dataset as tensors for one task.
struct TaskTensors {
  torch::Tensor frames;  // [N, F, H, W, 3] uint8
  torch::Tensor target;  // pose: [N] int64 class; depth [N, 1, H, W]; normal [N, 3, H, W]; flows [N, 2|3, H, W]
  torch::Tensor valid;   // dense tasks: [N, H, W] bool; pose: undefined
  std::int64_t size() const { return frames.size(0); }
};
// Checks that the dataset is of the task's kind (an error names the folder otherwise).
TaskTensors task_tensors(const sim::dataset::DownstreamDataset& data, Task task, const std::string& where);
sim::dataset::DownstreamDataset open_task_dataset(const std::string& dir, Task task);

// The training loss of a batch (mean over samples, or over valid pixels).
torch::Tensor task_loss(Task task, const torch::Tensor& prediction, const torch::Tensor& target, const torch::Tensor& valid);

// A metric summed over samples or valid pixels: value = sum / count.
struct MetricSum {
  double sum = 0, count = 0;
  double value() const { return count > 0 ? sum / count : 0.0; }
};
void add_to_metric(Task task, const torch::Tensor& prediction, const torch::Tensor& target, const torch::Tensor& valid,
                   MetricSum& metric);

// The task's metric (task_metric(task)) on the first `limit` samples (0: all), in eval mode.
double evaluate_task(DownstreamNet& net, const TaskTensors& data, Task task, std::int64_t limit, int batch,
                     torch::Device device);

// The metric of one prediction for every val sample: the training targets' per-pixel mean over
// their valid pixels (normals renormalised), or for pose the most frequent training class. The
// floor a network has to beat to have learnt anything from the images.
double mean_target_floor(const TaskTensors& train, const TaskTensors& val, Task task);

struct DownstreamProgress {
  long long step = 0, total_steps = 0;
  double loss = 0, loss_average = 0, learning_rate = 0, elapsed_s = 0, samples_per_s = 0;
  std::optional<double> val_metric;  // on the periodic passes (eval_samples samples)
  nlohmann::json to_json() const;
};

struct DownstreamHooks {
  std::function<void(const DownstreamProgress&)> on_progress;
  std::function<bool()> should_stop;  // true: the loop ends after this step (the checkpoint is saved)
};

struct DownstreamResult {
  double metric = 0;      // on the whole val dataset after the last step (no selection)
  double floor = 0;       // mean_target_floor on the same data
  std::optional<double> test_metric;  // the final network on test_data, when the config names it
  std::int64_t test_samples = 0;
  long long steps = 0;
  double train_seconds = 0;
  std::int64_t train_samples = 0, val_samples = 0;
};

// Trains one task from `config` and evaluates the final network on val_data (and test_data when
// given); writes the
// checkpoint (model "downstream") to `checkpoint` when it is not empty.
DownstreamResult train_downstream(const DownstreamConfig& config, const std::string& checkpoint, torch::Device device,
                                  const DownstreamHooks& hooks = {});

// A checkpoint written by train_downstream, with its config.
struct LoadedDownstream {
  DownstreamConfig config;
  DownstreamNet net{nullptr};
};
LoadedDownstream load_downstream(const std::string& path);

}  // namespace segnav::models::downstream
