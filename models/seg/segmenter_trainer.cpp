#include "models/seg/segmenter_trainer.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <map>
#include <numeric>
#include <random>

#include "models/core/checkpoint.h"
#include "models/core/schedule.h"
#include "models/core/supervised_loop.h"
#include "models/core/torch_runtime.h"
#include "models/seg/segmentation_loss.h"
#include "models/seg/segmenter.h"
#include "sims/core/check.h"

namespace segnav::models::seg {
namespace {

using Clock = std::chrono::steady_clock;
using sim::dataset::SegFrame;

double since(Clock::time_point t) { return std::chrono::duration<double>(Clock::now() - t).count(); }

// Frames (all of one size) as uint8 tensors: rgb [n, H, W, 3], semantic [n, H, W].
std::pair<torch::Tensor, torch::Tensor> stack_frames(const std::vector<const SegFrame*>& frames) {
  const auto n = static_cast<int64_t>(frames.size());
  const int h = frames.front()->height, w = frames.front()->width;
  auto rgb = torch::empty({n, h, w, 3}, torch::kUInt8), semantic = torch::empty({n, h, w}, torch::kUInt8);
  for (int64_t i = 0; i < n; ++i) {
    const auto& f = *frames[static_cast<std::size_t>(i)];
    SEGNAV_CHECK(f.width == w && f.height == h, "frames of one batch must have one size");
    std::memcpy(rgb[i].data_ptr<std::uint8_t>(), f.rgb.data(), f.rgb.size());
    std::memcpy(semantic[i].data_ptr<std::uint8_t>(), f.semantic.data(), f.semantic.size());
  }
  return {rgb, semantic};
}

// Linear warmup to lr, then linear decay to lr * lr_end_fraction at the last step.
double learning_rate(const SegmenterTrainConfig& t, long long step) {
  return core::warmup_linear_decay(t.lr, t.warmup_steps, t.steps, t.lr_end_fraction, step);
}

// AdamW with Mask2Former's exemption of norms and biases (and embeddings) from weight decay.
std::unique_ptr<torch::optim::AdamW> make_optimizer(SegmenterNetImpl& net, const SegmenterTrainConfig& t) {
  std::vector<torch::Tensor> decay, no_decay;
  for (const auto& p : net.named_parameters()) {
    const bool exempt = p.value().dim() <= 1 || p.key().find("query_") != std::string::npos ||
                        p.key().find("level_embedding") != std::string::npos;
    (exempt ? no_decay : decay).push_back(p.value());
  }
  std::vector<torch::optim::OptimizerParamGroup> groups;
  groups.emplace_back(decay, std::make_unique<torch::optim::AdamWOptions>(
                                 torch::optim::AdamWOptions(t.lr).weight_decay(t.weight_decay)));
  groups.emplace_back(no_decay,
                      std::make_unique<torch::optim::AdamWOptions>(torch::optim::AdamWOptions(t.lr).weight_decay(0)));
  return std::make_unique<torch::optim::AdamW>(groups, torch::optim::AdamWOptions(t.lr));
}

std::vector<std::uint8_t> to_bytes(const torch::Tensor& t) {
  auto c = t.to(torch::kCPU).contiguous();
  return {c.data_ptr<std::uint8_t>(), c.data_ptr<std::uint8_t>() + c.numel()};
}

}  // namespace

nlohmann::json SegmenterProgress::to_json() const {
  return {{"step", step},
          {"total_steps", total_steps},
          {"loss", loss},
          {"loss_average", loss_average},
          {"class_loss", class_loss},
          {"mask_loss", mask_loss},
          {"dice_loss", dice},
          {"learning_rate", learning_rate},
          {"images_per_s", images_per_s},
          {"elapsed_s", elapsed_s},
          {"eta_s", eta_s},
          {"validation", validation}};
}

struct Segmenter::State {
  SegmenterConfig config;
  SegmenterNet net{nullptr};
  torch::Device device = torch::kCPU;
  sim::dataset::ColourClassifier colour;
  std::string checkpoint;
  nlohmann::json metrics;
};

Segmenter::Segmenter(std::unique_ptr<State> state) : state_(std::move(state)) {}
Segmenter::~Segmenter() = default;
const SegmenterConfig& Segmenter::config() const { return state_->config; }
const sim::dataset::ColourClassifier& Segmenter::colour_classifier() const { return state_->colour; }
const std::string& Segmenter::checkpoint() const { return state_->checkpoint; }
const nlohmann::json& Segmenter::training_metrics() const { return state_->metrics; }

std::shared_ptr<Segmenter> Segmenter::load(const std::string& checkpoint, const std::string& device) {
  auto s = std::make_unique<State>();
  const auto meta = read_checkpoint_meta(checkpoint, kSegmenterModel);
  s->config = SegmenterConfig::from_json(meta.config);
  s->device = parse_device(device);
  s->net = SegmenterNet(s->config.model);
  load_checkpoint(checkpoint, kSegmenterModel, *s->net, nullptr);
  s->net->to(s->device);
  s->net->eval();
  if (meta.metrics.contains("colour_classifier"))
    s->colour = sim::dataset::ColourClassifier::from_json(meta.metrics["colour_classifier"]);
  s->checkpoint = checkpoint;
  s->metrics = meta.metrics;
  s->metrics.erase("colour_classifier");
  return std::make_shared<Segmenter>(std::move(s));
}

std::vector<std::uint8_t> Segmenter::predict(const std::uint8_t* rgb, int n, int height, int width) {
  torch::NoGradGuard no_grad;
  const int r = state_->config.model.resolution;
  constexpr int kChunk = 64;
  std::vector<std::uint8_t> out;
  out.reserve(static_cast<std::size_t>(n) * height * width);
  for (int begin = 0; begin < n; begin += kChunk) {
    const int count = std::min(kChunk, n - begin);
    auto frames = torch::from_blob(const_cast<std::uint8_t*>(rgb) + static_cast<std::size_t>(begin) * height * width * 3,
                                   {count, height, width, 3}, torch::kUInt8);
    auto images = normalise_rgb(frames.to(state_->device));
    if (height != r || width != r)
      images = torch::nn::functional::interpolate(
          images, torch::nn::functional::InterpolateFuncOptions().size(std::vector<int64_t>{r, r}).mode(torch::kBilinear).align_corners(false));
    auto result = state_->net->forward(images);
    const auto maps = to_bytes(semantic_inference(result.class_logits(), result.mask_logits(), height, width));
    out.insert(out.end(), maps.begin(), maps.end());
  }
  return out;
}

SegmenterTrainResult train_segmenter(const SegmenterTrainOptions& options, const SegmenterHooks& hooks) {
  auto config = options.config;
  CheckpointMeta meta;
  if (!options.resume.empty()) {
    meta = read_checkpoint_meta(options.resume, kSegmenterModel);
    const auto saved = SegmenterConfig::from_json(meta.config);
    if (!options.config_given) config = saved;
    SEGNAV_CHECK(saved.to_json()["model"] == config.to_json()["model"],
                 options.resume + ": its model config differs from the given config's; resume without --config "
                                  "or with the config it was trained with");
  }
  const auto& t = config.train;
  const auto device = parse_device(options.device);
  torch::manual_seed(t.seed);
  auto generator = at::detail::createCPUGenerator(t.seed * 7919 + 1);
  std::mt19937_64 rng(t.seed);

  const auto data = sim::dataset::SegmentationDataset::open(t.dataset);
  const int r = config.model.resolution;
  SEGNAV_CHECK(data.width() == r && data.height() == r,
               t.dataset + ": frames are " + std::to_string(data.width()) + "x" + std::to_string(data.height()) +
                   " but model.resolution is " + std::to_string(r) +
                   "; generate the dataset at that size (segnav dataset segmentation --width --height)");
  SEGNAV_CHECK(data.size() >= 1, t.dataset + ": the dataset has no frames");
  sim::dataset::ColourClassifier colour;
  if (meta.metrics.contains("colour_classifier")) colour = sim::dataset::ColourClassifier::from_json(meta.metrics["colour_classifier"]);
  else colour.fit(data);
  std::vector<SegFrame> val_frames;
  if (!t.val_dataset.empty()) {
    const auto val = sim::dataset::SegmentationDataset::open(t.val_dataset);
    for (int i = 0; i < std::min(val.size(), t.eval_frames); ++i) val_frames.push_back(val.frame(i));
  }

  SegmenterNet net(config.model);
  net->to(device);
  auto optimizer = make_optimizer(*net, t);
  long long step = 0;
  if (!options.resume.empty()) {
    meta = load_checkpoint(options.resume, kSegmenterModel, *net, optimizer.get());
    step = meta.step;
  }

  SegmenterTrainResult result;
  SegmenterProgress progress;
  progress.total_steps = t.steps;
  auto save = [&] {
    if (options.out_dir.empty()) return;
    CheckpointMeta m;
    m.model = kSegmenterModel;
    m.step = m.updates = progress.step = step;
    m.config = config.to_json();
    m.metrics = progress.to_json();
    m.metrics["colour_classifier"] = colour.to_json();
    result.checkpoint = save_latest_checkpoint(options.out_dir, m, *net, optimizer.get());
    if (hooks.on_checkpoint) hooks.on_checkpoint(result.checkpoint, progress);
  };
  auto validate = [&] {
    if (val_frames.empty()) return;
    net->eval();
    auto s = std::make_unique<Segmenter::State>();
    s->config = config;
    s->net = net;
    s->device = device;
    s->colour = colour;
    Segmenter segmenter(std::move(s));
    auto v = evaluate_segmenter(segmenter, val_frames);
    progress.validation = {{"step", step},
                           {"miou_goal", v["segmenter"]["miou_goal"]},
                           {"miou_all", v["segmenter"]["miou_all"]},
                           {"pixel_accuracy", v["segmenter"]["pixel_accuracy"]}};
    net->train();
  };

  double loss_sum = 0;
  int loss_count = 0;
  std::uniform_int_distribution<int> pick(0, data.size() - 1);
  std::bernoulli_distribution flip(0.5);
  core::SupervisedSchedule schedule;
  schedule.total_steps = t.steps;
  schedule.first_step = step;
  schedule.max_steps = options.max_steps;
  schedule.log_every = t.log_every;
  schedule.eval_every = t.eval_every;
  schedule.checkpoint_every = t.checkpoint_every;
  schedule.items_per_step = t.batch;
  core::SupervisedSteps loop;
  loop.should_stop = hooks.should_stop;
  loop.step = [&](long long done) {
    const double lr = learning_rate(t, done);
    for (auto& group : optimizer->param_groups()) static_cast<torch::optim::AdamWOptions&>(group.options()).lr(lr);
    std::vector<const SegFrame*> batch;
    for (int i = 0; i < t.batch; ++i) batch.push_back(&data.frame(pick(rng)));
    auto [rgb, semantic] = stack_frames(batch);
    if (t.flip) {
      std::vector<int64_t> flipped;
      for (int i = 0; i < t.batch; ++i)
        if (flip(rng)) flipped.push_back(i);
      if (!flipped.empty()) {
        auto idx = torch::tensor(flipped, torch::kLong);
        rgb.index_put_({idx}, rgb.index_select(0, idx).flip(2));
        semantic.index_put_({idx}, semantic.index_select(0, idx).flip(2));
      }
    }
    auto out = net->forward(normalise_rgb(rgb.to(device)));
    const auto targets = make_targets(semantic.to(device));
    const auto terms = segmentation_loss(out.decoder, targets, config.loss, generator);
    optimizer->zero_grad();
    terms.total.backward();
    torch::nn::utils::clip_grad_norm_(net->parameters(), t.max_grad_norm);
    optimizer->step();
    step = done + 1;
    progress.step = step;
    progress.loss = terms.total.item<double>();
    progress.class_loss = terms.class_loss;
    progress.mask_loss = terms.mask_loss;
    progress.dice = terms.dice;
    progress.learning_rate = lr;
    loss_sum += progress.loss;
    ++loss_count;
  };
  loop.validate = [&](long long) { validate(); };
  loop.report = [&](long long, const core::SupervisedTiming& timing) {
    progress.elapsed_s = timing.elapsed_s;
    progress.images_per_s = timing.items_per_s;
    progress.eta_s = timing.eta_s;
    progress.loss_average = loss_sum / loss_count;
    loss_sum = 0;
    loss_count = 0;
    if (hooks.on_progress) hooks.on_progress(progress);
  };
  loop.checkpoint = [&](long long, double elapsed_s) {
    progress.elapsed_s = elapsed_s;
    save();
  };
  net->train();
  const auto ran = core::run_supervised_loop(schedule, loop);
  progress.elapsed_s = ran.seconds;
  result.step = step;
  result.seconds = ran.seconds;
  result.last = progress;
  return result;
}

void export_segmenter(const std::string& checkpoint, const std::string& out) {
  SegmenterNet net(SegmenterConfig::from_json(read_checkpoint_meta(checkpoint, kSegmenterModel).config).model);
  export_checkpoint(checkpoint, out, kSegmenterModel, *net);
}

nlohmann::json evaluate_segmenter(Segmenter& segmenter, const std::vector<SegFrame>& frames, int batch,
                                  const std::function<void(int done, int total)>& progress,
                                  const PredictedFrameHook& on_frame) {
  sim::task::ConfusionMatrix learned, colour;
  std::map<std::string, sim::task::ConfusionMatrix> learned_by_scene;  // for the intervals
  const bool has_colour = segmenter.colour_classifier().fitted();
  const auto start = Clock::now();
  double inference_s = 0;
  std::vector<std::uint8_t> guess;  // the colour floor's map of one frame
  std::size_t i = 0;
  while (i < frames.size()) {
    // A batch of frames of one size.
    std::vector<const SegFrame*> group;
    const int w = frames[i].width, h = frames[i].height;
    while (i < frames.size() && static_cast<int>(group.size()) < batch && frames[i].width == w && frames[i].height == h)
      group.push_back(&frames[i++]);
    const auto [rgb, semantic] = stack_frames(group);
    const auto begin = Clock::now();
    const auto predicted = segmenter.predict(rgb.data_ptr<std::uint8_t>(), static_cast<int>(group.size()), h, w);
    inference_s += since(begin);
    const std::size_t pixels = static_cast<std::size_t>(w) * h;
    for (std::size_t k = 0; k < group.size(); ++k) {
      learned.add(predicted.data() + k * pixels, group[k]->semantic.data(), pixels);
      learned_by_scene[group[k]->scene_id].add(predicted.data() + k * pixels, group[k]->semantic.data(), pixels);
      if (on_frame) on_frame(*group[k], predicted.data() + k * pixels);
      if (has_colour) {
        guess.resize(pixels);
        segmenter.colour_classifier().predict(group[k]->rgb.data(), pixels, guess.data());
        colour.add(guess.data(), group[k]->semantic.data(), pixels);
      }
    }
    if (progress) progress(static_cast<int>(i), static_cast<int>(frames.size()));
  }
  nlohmann::json out = {{"checkpoint", segmenter.checkpoint()},
                        {"frames", frames.size()},
                        {"segmenter", learned.to_json()},
                        {"seconds", since(start)},
                        {"ms_per_frame", frames.empty() ? 0.0 : 1000 * inference_s / static_cast<double>(frames.size())}};
  out["colour_baseline"] = has_colour ? colour.to_json() : nlohmann::json(nullptr);
  std::vector<sim::task::ConfusionMatrix> clusters;
  for (const auto& [scene, m] : learned_by_scene) clusters.push_back(m);
  out["segmenter"]["intervals"] = sim::task::bootstrap_miou(clusters);  // scenes resampled
  return out;
}

nlohmann::json bench_segmenter(const SegmenterConfig& config, int threads, int inference_frames, int train_steps) {
  const auto runtime = configure_torch(threads);
  const int r = config.model.resolution, B = config.train.batch;
  torch::manual_seed(0);
  SegmenterNet net(config.model);
  // A synthetic scene-like batch: a 4x4 grid of category blocks, 8 categories per frame.
  auto rgb = torch::randint(0, 256, {B, r, r, 3}).to(torch::kUInt8);
  auto blocks = torch::randint(1, 9, {B, 4, 4}).mul(4).to(torch::kUInt8);
  auto semantic = blocks.repeat_interleave(r / 4, 1).repeat_interleave(r / 4, 2).contiguous();
  auto generator = at::detail::createCPUGenerator(1);

  net->eval();
  std::vector<double> latencies;
  {
    torch::NoGradGuard no_grad;
    auto one = normalise_rgb(rgb.slice(0, 0, 1));
    for (int i = 0; i < 3 + inference_frames; ++i) {
      const auto begin = Clock::now();
      auto out = net->forward(one);
      semantic_inference(out.class_logits(), out.mask_logits(), r, r);
      if (i >= 3) latencies.push_back(1000 * since(begin));
    }
  }
  std::sort(latencies.begin(), latencies.end());
  // Batched inference (an evaluation's or a vectorised environment's batch): per-frame time of
  // batches of 32, the median over the batches.
  constexpr int kInferenceBatch = 32;
  std::vector<double> batched;
  {
    torch::NoGradGuard no_grad;
    auto many = normalise_rgb(rgb.repeat({(kInferenceBatch + B - 1) / B, 1, 1, 1}).slice(0, 0, kInferenceBatch));
    const int batches = std::max(3, inference_frames / kInferenceBatch);
    for (int i = 0; i < 1 + batches; ++i) {
      const auto begin = Clock::now();
      auto out = net->forward(many);
      semantic_inference(out.class_logits(), out.mask_logits(), r, r);
      if (i >= 1) batched.push_back(1000 * since(begin) / kInferenceBatch);
    }
  }
  std::sort(batched.begin(), batched.end());

  net->train();
  auto optimizer = make_optimizer(*net, config.train);
  const auto targets = make_targets(semantic);
  const auto images = normalise_rgb(rgb);
  double train_s = 0, forward_s = 0, loss_s = 0;
  for (int i = 0; i < 1 + train_steps; ++i) {
    const auto begin = Clock::now();
    auto out = net->forward(images);
    const auto forwarded = Clock::now();
    auto terms = segmentation_loss(out.decoder, targets, config.loss, generator);
    const auto lossed = Clock::now();
    optimizer->zero_grad();
    terms.total.backward();
    optimizer->step();
    if (i == 0) continue;
    train_s += since(begin);
    forward_s += std::chrono::duration<double>(forwarded - begin).count();
    loss_s += std::chrono::duration<double>(lossed - forwarded).count();
  }
  long long parameters = 0;
  for (const auto& p : net->parameters()) parameters += p.numel();
  return {{"resolution", r},
          {"threads", runtime.intra_op_threads},
          {"parameters", parameters},
          {"inference_ms_median", latencies.empty() ? 0.0 : latencies[latencies.size() / 2]},
          {"inference_ms_mean", latencies.empty() ? 0.0 : std::accumulate(latencies.begin(), latencies.end(), 0.0) / latencies.size()},
          {"inference_frames", inference_frames},
          {"batched_inference_ms_per_frame", batched[batched.size() / 2]},
          {"batched_inference_batch", kInferenceBatch},
          {"train_batch", B},
          {"train_steps", train_steps},
          {"train_images_per_s", train_s > 0 ? train_steps * B / train_s : 0.0},
          // Per training step: forward pass, matching + loss, backward + AdamW.
          {"train_step_ms", {{"forward", 1000 * forward_s / std::max(1, train_steps)},
                             {"loss", 1000 * loss_s / std::max(1, train_steps)},
                             {"backward", 1000 * (train_s - forward_s - loss_s) / std::max(1, train_steps)}}}};
}

}  // namespace segnav::models::seg
