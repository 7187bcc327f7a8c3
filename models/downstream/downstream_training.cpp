#include "models/downstream/downstream_training.h"

#include <cmath>
#include <cstring>
#include <random>

#include "models/core/checkpoint.h"
#include "models/core/schedule.h"
#include "models/core/supervised_loop.h"
#include "sims/core/check.h"

namespace segnav::models::downstream {

namespace {

namespace ds = sim::dataset;

// Interleaved per-pixel values (H * W * C) of one sample -> [C, H, W].
torch::Tensor planar(const std::vector<float>& values, std::int64_t h, std::int64_t w, std::int64_t c, const std::string& what) {
  SEGNAV_CHECK(values.size() == static_cast<std::size_t>(h) * w * c, what + ": expected " +
                                                                       std::to_string(static_cast<long long>(h) * w * c) +
                                                                       " values, got " + std::to_string(values.size()));
  return torch::from_blob(const_cast<float*>(values.data()), {h, w, c}, torch::kFloat).permute({2, 0, 1}).clone();
}

// Mean of `per_pixel` [B, H, W] over the valid pixels (0 when there are none).
torch::Tensor masked_mean(const torch::Tensor& per_pixel, const torch::Tensor& valid) {
  const auto v = valid.to(per_pixel.dtype());
  return (per_pixel * v).sum() / v.sum().clamp_min(1.0);
}

// Per-pixel error [B, H, W] of the dense tasks, in the metric's units.
torch::Tensor metric_error(Task task, const torch::Tensor& p, const torch::Tensor& t) {
  switch (task) {
    case Task::kDepth: return (p - t).abs().squeeze(1) / t.squeeze(1).clamp_min(1e-6);
    case Task::kNormal: return torch::acos((p * t).sum(1).clamp(-1.0, 1.0)) * (180.0 / M_PI);
    default: return (p - t).pow(2).sum(1).sqrt();  // end-point error
  }
}

}  // namespace

ds::DownstreamDataset open_task_dataset(const std::string& dir, Task task) {
  auto data = ds::DownstreamDataset::open(dir);
  SEGNAV_CHECK(data.kind() == dataset_kind(task),
               dir + ": a '" + ds::downstream_kind_name(data.kind()) + "' dataset, but " + task_name(task) + " needs a '" +
                   ds::downstream_kind_name(dataset_kind(task)) + "' one (segnav dataset downstream --kind " +
                   ds::downstream_kind_name(dataset_kind(task)) + ")");
  SEGNAV_CHECK(data.size() > 0, dir + ": the dataset has no samples");
  return data;
}

TaskTensors task_tensors(const ds::DownstreamDataset& data, Task task, const std::string& where) {
  SEGNAV_CHECK(data.kind() == dataset_kind(task), where + ": not a dataset of the kind " + task_name(task) + " reads");
  const std::int64_t n = data.size(), h = data.height(), w = data.width();
  const auto f = static_cast<std::int64_t>(data.sample(0).frames.size());
  TaskTensors out;
  out.frames = torch::empty({n, f, h, w, 3}, torch::kUInt8);
  const bool dense = task != Task::kPose;
  const std::int64_t c = task == Task::kDepth ? 1 : task == Task::kOpticalFlow ? 2 : 3;
  if (dense) {
    out.target = torch::empty({n, c, h, w}, torch::kFloat);
    out.valid = torch::empty({n, h, w}, torch::kBool);
  } else {
    out.target = torch::empty({n}, torch::kLong);
  }
  const std::size_t frame_bytes = static_cast<std::size_t>(h) * w * 3;
  for (int i = 0; i < static_cast<int>(n); ++i) {
    const auto& s = data.sample(i);
    const std::string at = where + " sample " + std::to_string(i);
    SEGNAV_CHECK(static_cast<std::int64_t>(s.frames.size()) == f, at + ": " + std::to_string(s.frames.size()) + " frames, the first had " + std::to_string(f));
    for (std::int64_t k = 0; k < f; ++k) {
      SEGNAV_CHECK(s.frames[static_cast<std::size_t>(k)].size() == frame_bytes, at + ": a frame of the wrong size");
      std::memcpy(out.frames[i][k].data_ptr<std::uint8_t>(), s.frames[static_cast<std::size_t>(k)].data(), frame_bytes);
    }
    if (!dense) {
      SEGNAV_CHECK(s.pose_label >= 0 && s.pose_label < ds::kPoseClasses, at + ": pose label " + std::to_string(s.pose_label) + " outside 0..63");
      out.target[i] = s.pose_label;
      continue;
    }
    const auto& values = task == Task::kDepth ? s.depth : task == Task::kNormal ? s.normal
                         : task == Task::kOpticalFlow ? s.optical_flow : s.scene_flow;
    out.target[i].copy_(planar(values, h, w, c, at));
    SEGNAV_CHECK(s.valid.size() == static_cast<std::size_t>(h) * w, at + ": a valid mask of the wrong size");
    out.valid[i].copy_(torch::from_blob(const_cast<std::uint8_t*>(s.valid.data()), {h, w}, torch::kUInt8).to(torch::kBool));
  }
  return out;
}

torch::Tensor task_loss(Task task, const torch::Tensor& p, const torch::Tensor& t, const torch::Tensor& valid) {
  switch (task) {
    case Task::kPose: return torch::nn::functional::cross_entropy(p, t);
    case Task::kNormal: return masked_mean(1 - (p * t).sum(1), valid);  // cosine similarity loss
    default: return masked_mean((p - t).abs().mean(1), valid);          // L1
  }
}

void add_to_metric(Task task, const torch::Tensor& p, const torch::Tensor& t, const torch::Tensor& valid, MetricSum& m) {
  torch::NoGradGuard no_grad;
  if (task == Task::kPose) {
    m.sum += p.argmax(1).eq(t).sum().item<double>();
    m.count += static_cast<double>(t.size(0));
    return;
  }
  auto ok = valid;
  if (task == Task::kDepth) ok = valid & t.squeeze(1).gt(0);  // abs rel divides by the true depth
  const auto e = metric_error(task, p, t);
  m.sum += (e * ok.to(e.dtype())).sum().item<double>();
  m.count += ok.sum().item<double>();
}

double evaluate_task(DownstreamNet& net, const TaskTensors& data, Task task, std::int64_t limit, int batch,
                     torch::Device device) {
  torch::NoGradGuard no_grad;
  const bool was_training = net->is_training();
  net->eval();
  const std::int64_t n = limit > 0 ? std::min(limit, data.size()) : data.size();
  MetricSum metric;
  for (std::int64_t i = 0; i < n; i += batch) {
    const std::int64_t j = std::min(n, i + batch);
    const auto p = net->forward(data.frames.slice(0, i, j).to(device)).cpu();
    add_to_metric(task, p, data.target.slice(0, i, j), data.valid.defined() ? data.valid.slice(0, i, j) : torch::Tensor(), metric);
  }
  if (was_training) net->train();
  return metric.value();
}

double mean_target_floor(const TaskTensors& train, const TaskTensors& val, Task task) {
  torch::NoGradGuard no_grad;
  MetricSum metric;
  if (task == Task::kPose) {
    const auto counts = torch::bincount(train.target, {}, sim::dataset::kPoseClasses);
    const auto guess = torch::full({val.size()}, counts.argmax().item<std::int64_t>(), torch::kLong);
    add_to_metric(task, torch::one_hot(guess, sim::dataset::kPoseClasses).to(torch::kFloat), val.target, {}, metric);
    return metric.value();
  }
  const auto w = train.valid.to(torch::kFloat).unsqueeze(1);  // [N, 1, H, W]
  auto mean = (train.target * w).sum(0) / w.sum(0).clamp_min(1.0);  // [C, H, W]
  if (task == Task::kNormal) mean = torch::nn::functional::normalize(mean, torch::nn::functional::NormalizeFuncOptions().dim(0).eps(1e-6));
  for (std::int64_t i = 0; i < val.size(); i += 256) {
    const std::int64_t j = std::min(val.size(), i + 256);
    add_to_metric(task, mean.unsqueeze(0).expand({j - i, -1, -1, -1}), val.target.slice(0, i, j), val.valid.slice(0, i, j), metric);
  }
  return metric.value();
}

nlohmann::json DownstreamProgress::to_json() const {
  nlohmann::json j = {{"step", step}, {"total_steps", total_steps}, {"loss", loss}, {"loss_average", loss_average},
                      {"learning_rate", learning_rate}, {"elapsed_s", elapsed_s}, {"samples_per_s", samples_per_s}};
  if (val_metric) j["val_metric"] = *val_metric;
  return j;
}

DownstreamResult train_downstream(const DownstreamConfig& config, const std::string& checkpoint, torch::Device device,
                                  const DownstreamHooks& hooks) {
  config.validate();
  const Task task = config.task_kind();
  SEGNAV_CHECK(!config.train_data.empty() && !config.val_data.empty(), "train_data and val_data: both dataset folders are needed");
  const auto train = task_tensors(open_task_dataset(config.train_data, task), task, config.train_data);
  const auto val = task_tensors(open_task_dataset(config.val_data, task), task, config.val_data);
  SEGNAV_CHECK(train.frames.sizes().slice(1) == val.frames.sizes().slice(1),
               config.val_data + ": its samples differ in size from " + config.train_data + "'s");
  std::optional<TaskTensors> test;
  if (!config.test_data.empty()) {
    test = task_tensors(open_task_dataset(config.test_data, task), task, config.test_data);
    SEGNAV_CHECK(train.frames.sizes().slice(1) == test->frames.sizes().slice(1),
                 config.test_data + ": its samples differ in size from " + config.train_data + "'s");
  }

  torch::manual_seed(config.seed);
  const auto sizes = encoder_sizes(config.encoder);
  DownstreamNet net(task, sizes, config);
  if (config.pretrained()) load_pretrained_resnet(config.encoder, net->resnet);
  net->to(device);
  // One parameter group per peak learning rate: the heads', then the encoder's unless frozen.
  const auto adam = [&](double lr) { return torch::optim::AdamOptions(lr).weight_decay(config.weight_decay); };
  std::vector<double> peak_lr{config.learning_rate};
  std::vector<torch::optim::OptimizerParamGroup> groups;
  groups.emplace_back(net->head_parameters(), std::make_unique<torch::optim::AdamOptions>(adam(config.learning_rate)));
  if (config.freeze_encoder) {
    for (auto& p : net->encoder_parameters()) p.set_requires_grad(false);
  } else {
    peak_lr.push_back(config.encoder_learning_rate > 0 ? config.encoder_learning_rate : config.learning_rate);
    groups.emplace_back(net->encoder_parameters(), std::make_unique<torch::optim::AdamOptions>(adam(peak_lr.back())));
  }
  torch::optim::Adam optimiser(std::move(groups), adam(config.learning_rate));

  std::mt19937_64 rng(config.seed * 2654435761ull + 17);
  std::uniform_int_distribution<std::int64_t> pick(0, train.size() - 1);
  double average = 0, value = 0, lr = 0;
  std::optional<double> val_metric;
  core::SupervisedSchedule schedule;
  schedule.total_steps = config.total_steps();
  schedule.log_every = config.log_every;
  schedule.eval_every = config.eval_every;
  schedule.items_per_step = config.batch;
  schedule.report_validations = true;  // a validation's number rides on its own row
  schedule.skip_final_row = true;      // the last row comes with the final metric
  core::SupervisedSteps loop;
  loop.should_stop = hooks.should_stop;
  loop.step = [&](long long step) {
    lr = core::warmup_linear_decay(config.learning_rate, config.total_steps() / 20, config.total_steps(), 0.0, step);
    for (std::size_t g = 0; g < peak_lr.size(); ++g)
      static_cast<torch::optim::AdamOptions&>(optimiser.param_groups()[g].options())
          .lr(core::warmup_linear_decay(peak_lr[g], config.total_steps() / 20, config.total_steps(), 0.0, step));
    std::vector<std::int64_t> idx(static_cast<std::size_t>(config.batch));
    for (auto& i : idx) i = pick(rng);
    const auto index = torch::tensor(idx, torch::kLong);
    const auto frames = train.frames.index_select(0, index).to(device);
    const auto target = train.target.index_select(0, index).to(device);
    const auto valid = train.valid.defined() ? train.valid.index_select(0, index).to(device) : torch::Tensor();
    const auto loss = task_loss(task, net->forward(frames), target, valid);
    optimiser.zero_grad();
    loss.backward();
    optimiser.step();
    value = loss.item<double>();
    average = step == 0 ? value : 0.95 * average + 0.05 * value;
  };
  loop.validate = [&](long long) { val_metric = evaluate_task(net, val, task, config.eval_samples, config.batch, device); };
  loop.report = [&](long long step, const core::SupervisedTiming& timing) {
    if (!hooks.on_progress) return;
    DownstreamProgress p;
    p.step = step;
    p.total_steps = config.total_steps();
    p.loss = value;
    p.loss_average = average;
    p.learning_rate = lr;
    p.elapsed_s = timing.elapsed_s;
    p.samples_per_s = timing.items_per_s;
    p.val_metric = val_metric;
    val_metric.reset();
    hooks.on_progress(p);
  };
  net->train();
  const auto ran = core::run_supervised_loop(schedule, loop);
  const long long step = ran.step;
  DownstreamResult result;
  result.steps = step;
  result.train_seconds = ran.seconds;
  result.metric = evaluate_task(net, val, task, 0, config.batch, device);
  result.floor = mean_target_floor(train, val, task);
  result.train_samples = train.size();
  result.val_samples = val.size();
  if (test) {
    result.test_metric = evaluate_task(net, *test, task, 0, config.batch, device);
    result.test_samples = test->size();
  }
  if (hooks.on_progress) {
    DownstreamProgress p;
    p.step = step;
    p.total_steps = config.total_steps();
    p.loss = p.loss_average = average;
    p.elapsed_s = result.train_seconds;
    p.samples_per_s = static_cast<double>(step) * config.batch / std::max(1e-9, result.train_seconds);
    p.val_metric = result.metric;
    hooks.on_progress(p);
  }
  if (!checkpoint.empty()) {
    CheckpointMeta meta;
    meta.model = "downstream";
    meta.updates = step;
    meta.config = {{"config", config.to_json()},
                   {"encoder_sizes", {{"base_channels", sizes.base_channels}, {"groups", sizes.groups}}}};
    meta.metrics = {{task_metric(task).name, result.metric}, {"val_samples", result.val_samples}};
    net->to(torch::kCPU);
    save_checkpoint(checkpoint, meta, *net, nullptr);
  }
  return result;
}

LoadedDownstream load_downstream(const std::string& path) {
  const auto meta = read_checkpoint_meta(path, "downstream");
  LoadedDownstream out;
  sac::SacModelConfig sizes;
  try {
    out.config = DownstreamConfig::from_json(meta.config.at("config"));
    sizes.base_channels = meta.config.at("encoder_sizes").at("base_channels");
    sizes.groups = meta.config.at("encoder_sizes").at("groups");
  } catch (const std::exception& e) {
    throw Error(path + ": the checkpoint's config is not a downstream config (" + e.what() + ")");
  }
  out.net = DownstreamNet(out.config.task_kind(), sizes, out.config);
  load_checkpoint(path, "downstream", *out.net, nullptr);
  return out;
}

}  // namespace segnav::models::downstream
