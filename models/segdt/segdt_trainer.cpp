#include "models/segdt/segdt_trainer.h"

#include <torch/torch.h>

#include <algorithm>
#include <chrono>
#include <cstring>
#include <filesystem>
#include <random>

#include "models/core/checkpoint.h"
#include "models/core/schedule.h"
#include "models/core/supervised_loop.h"
#include "models/core/torch_runtime.h"
#include "models/seg/segmentation_loss.h"
#include "models/seg/segmenter_trainer.h"
#include "models/segdt/segdt.h"
#include "models/segdt/segdt_training.h"
#include "sims/core/check.h"
#include "sims/dataset/trajectory_data.h"
#include "sims/scene/categories.h"

namespace segnav::models::segdt {
namespace {

using Clock = std::chrono::steady_clock;
using sim::dataset::Trajectory;

// Windows of every trajectory, from their first step, for evaluation.
nlohmann::json validate(SegDTNetImpl& net, const std::vector<Trajectory>& val, int episodes, int context,
                        const torch::Device& device) {
  torch::NoGradGuard no_grad;
  net.eval();
  std::mt19937_64 rng(0);
  double agree = 0, frames = 0, iou_sum = 0, iou_frames = 0;
  const int n = std::min<int>(episodes, static_cast<int>(val.size()));
  for (int i = 0; i < n; ++i) {
    const auto& t = val[static_cast<std::size_t>(i)];
    const Batch b = make_batch({{&t, 0, std::min(t.steps(), context)}}, 0.f, rng, device);
    auto out = net.forward_sequence(b.in, 1, b.T, b.ground_truth_masks, b.use_ground_truth);
    agree += out.logits.argmax(-1).eq(b.probs.argmax(-1)).sum().item<double>();
    frames += b.T;
    auto iou = mask_ious(out.goal_masks, b.ground_truth_masks);
    auto ok = iou.ge(0);
    iou_sum += iou.masked_select(ok).sum().item<double>();
    iou_frames += ok.sum().item<double>();
  }
  net.train();
  return {{"episodes", n},
          {"frames", frames},
          {"action_accuracy", frames > 0 ? agree / frames : 0.0},
          {"goal_iou", iou_frames > 0 ? iou_sum / iou_frames : 0.0}};
}

}  // namespace

nlohmann::json SegDTProgress::to_json() const {
  nlohmann::json j = {{"phase", phase},
          {"step", step},
          {"total_steps", total_steps},
          {"loss", loss},
          {"action_loss", action_loss},
          {"value_loss", value_loss},
          {"segmentation_loss", segmentation_loss},
          {"action_accuracy", action_accuracy},
          {"goal_iou", goal_iou},
          {"learning_rate", learning_rate},
          {"steps_per_s", steps_per_s},
          {"elapsed_s", elapsed_s},
          {"eta_s", eta_s},
          {"validation", validation}};
  if (phase == "online") {
    j.update(nlohmann::json{{"env_steps", env_steps},
              {"ppo_loss", ppo_loss},
              {"rnn_policy_loss", rnn_policy_loss},
              {"success", segdt_success},
              {"spl", segdt_spl},
              {"episodes", segdt_episodes},
              {"rnn_success", rnn_success},
              {"rnn_spl", rnn_spl},
              {"rnn_episodes", rnn_episodes}});
  }
  return j;
}

SegDTTrainResult train_segdt_offline(const SegDTTrainOptions& options, const SegDTHooks& hooks) {
  auto config = options.config;
  CheckpointMeta meta;
  const bool resuming = !options.resume.empty();
  if (resuming) {
    meta = read_checkpoint_meta(options.resume, kSegDTModel);
    const auto saved = SegDTConfig::from_checkpoint(meta.config);
    if (!options.config_given) config = saved;
    config.model.segmenter = saved.model.segmenter;
    SEGNAV_CHECK(saved.to_json()["model"] == config.to_json()["model"],
                 options.resume + ": its model config differs from the given config's; resume without --config or "
                                  "with the config it was trained with");
  }
  const auto& t = config.train;
  const auto device = parse_device(options.device);
  torch::manual_seed(t.seed);
  auto generator = at::detail::createCPUGenerator(t.seed * 7919 + 1);
  std::mt19937_64 rng(t.seed);

  if (!resuming) {
    const auto seg_meta = read_checkpoint_meta(t.segmenter, seg::kSegmenterModel);
    config.model.segmenter = seg::SegmenterConfig::from_json(seg_meta.config).model;
  }
  const auto data = sim::dataset::TrajectoryDataset::open(t.dataset);
  const int R = config.model.segmenter.resolution;
  SEGNAV_CHECK(data.width == R && data.height == R,
               t.dataset + ": frames are " + std::to_string(data.width) + "x" + std::to_string(data.height) +
                   " but the segmenter's resolution is " + std::to_string(R) + "; record at that size");
  SEGNAV_CHECK(data.num_actions == config.model.num_actions,
               t.dataset + ": the teacher has " + std::to_string(data.num_actions) + " actions but model.num_actions is " +
                   std::to_string(config.model.num_actions));
  std::vector<Trajectory> val;
  if (!t.val_dataset.empty()) val = sim::dataset::TrajectoryDataset::open(t.val_dataset).trajectories;

  SegDTNet net(config.model);
  if (!resuming) {
    seg::SegmenterNet segmenter(config.model.segmenter);
    load_checkpoint(t.segmenter, seg::kSegmenterModel, *segmenter, nullptr);
    load_segmenter_modules(*net, *segmenter);
  }
  net->to(device);
  auto [optimizer, factors] = make_optimizer(*net, t);
  const auto [trainable, decoder_params] = learned_parameters(*net);
  long long step = 0;
  if (resuming) step = load_checkpoint(options.resume, kSegDTModel, *net, optimizer.get()).step;

  SegDTTrainResult result;
  SegDTProgress progress;
  progress.total_steps = t.steps;
  auto save = [&] {
    if (options.out_dir.empty()) return;
    CheckpointMeta m;
    m.model = kSegDTModel;
    m.step = m.updates = progress.step = step;
    m.config = config.to_json();
    m.metrics = progress.to_json();
    m.metrics["phase"] = "offline";
    m.metrics["dataset"] = data.meta_json.empty() ? nlohmann::json() : nlohmann::json::parse(data.meta_json);
    result.checkpoint = save_latest_checkpoint(options.out_dir, m, *net, optimizer.get());
    if (hooks.on_checkpoint) hooks.on_checkpoint(result.checkpoint, progress);
  };

  // Windows start anywhere a full context fits, so every step is seen.
  std::uniform_int_distribution<std::size_t> pick(0, data.trajectories.size() - 1);
  const auto grouped = length_groups(data.trajectories, t.batch);
  const int context = config.model.context_steps;
  LossTerms sum;
  int reported = 0;
  std::vector<Window> windows;
  Batch batch;
  LossTerms terms;
  core::SupervisedSchedule schedule;
  schedule.total_steps = t.steps;
  schedule.first_step = step;
  schedule.max_steps = options.max_steps;
  schedule.log_every = t.log_every;
  schedule.eval_every = val.empty() ? 0 : t.eval_every;
  schedule.checkpoint_every = t.checkpoint_every;
  core::SupervisedSteps loop;
  loop.should_stop = hooks.should_stop;
  loop.step = [&](long long done) {
    const double lr = core::warmup_linear_decay(t.lr, t.warmup_steps, t.steps, t.lr_end_fraction, done);
    for (std::size_t g = 0; g < optimizer->param_groups().size(); ++g)
      static_cast<torch::optim::AdamWOptions&>(optimizer->param_groups()[g].options()).lr(lr * factors[g]);
    windows.clear();
    // Drawn only when grouping, so that a run without it draws the windows it always drew.
    const std::size_t anchor = t.group_by_length ? pick(rng) : 0;
    for (int i = 0; i < t.batch; ++i) {
      const auto& trajectory = data.trajectories[t.group_by_length ? grouped[anchor][static_cast<std::size_t>(i)] : pick(rng)];
      const int span = std::max(0, trajectory.steps() - context);
      const int begin = std::uniform_int_distribution<int>(0, span)(rng);
      windows.push_back({&trajectory, begin, std::min(context, trajectory.steps() - begin)});
    }
    batch = make_batch(windows, t.ground_truth_mask_fraction, rng, device);
    terms = training_loss(*net, batch, config.loss, rng, generator);
    optimizer->zero_grad();
    terms.total.backward();
    // The decoder's gradients (from the segmentation loss, an order of magnitude larger than the
    // action loss) are clipped on their own, so they do not shrink the rest of the model's.
    torch::nn::utils::clip_grad_norm_(trainable, t.max_grad_norm);
    torch::nn::utils::clip_grad_norm_(decoder_params, t.max_grad_norm);
    optimizer->step();
    terms.total = torch::Tensor();  // the preview keeps the masks, not the graph
    step = done + 1;
    sum.action += terms.action;
    sum.value += terms.value;
    sum.segmentation += terms.segmentation;
    sum.accuracy += terms.accuracy;
    sum.goal_iou += terms.goal_iou;
    ++reported;
    progress.step = step;
    progress.learning_rate = lr;
  };
  loop.validate = [&](long long) {
    progress.validation = validate(*net, val, t.eval_episodes, context, device);
    progress.validation["step"] = step;
  };
  loop.report = [&](long long, const core::SupervisedTiming& timing) {
    progress.action_loss = sum.action / reported;
    progress.value_loss = sum.value / reported;
    progress.segmentation_loss = sum.segmentation / reported;
    progress.loss = config.loss.action_weight * progress.action_loss + config.loss.value_weight * progress.value_loss +
                    config.loss.segmentation_weight * progress.segmentation_loss;
    progress.action_accuracy = sum.accuracy / reported;
    progress.goal_iou = sum.goal_iou / reported;
    progress.elapsed_s = timing.elapsed_s;
    progress.steps_per_s = timing.items_per_s;
    progress.eta_s = timing.eta_s;
    sum = {};
    reported = 0;
    if (hooks.on_progress) hooks.on_progress(progress);
    if (hooks.on_preview) hooks.on_preview(preview_of(batch, terms, windows.front(), step));
  };
  loop.checkpoint = [&](long long, double elapsed_s) {
    progress.elapsed_s = elapsed_s;
    save();
  };
  net->train();
  const auto ran = core::run_supervised_loop(schedule, loop);
  result.step = step;
  result.seconds = ran.seconds;
  result.last = progress;
  return result;
}

void export_segdt(const std::string& checkpoint, const std::string& out) {
  SegDTNet net(SegDTConfig::from_checkpoint(read_checkpoint_meta(checkpoint, kSegDTModel).config).model);
  export_checkpoint(checkpoint, out, kSegDTModel, *net);
}

}  // namespace segnav::models::segdt

namespace segnav::models::segdt {

nlohmann::json bench_segdt(const SegDTConfig& given, int threads, int repeats, int train_steps,
                           const std::string& device_name) {
  const auto runtime = configure_torch(threads);
  const auto device = parse_device(device_name);
  // Kernels on a GPU run asynchronously: each timing waits for them.
  const auto seconds_since = [&](Clock::time_point begin) {
    if (device.is_cuda()) torch::cuda::synchronize();
    return std::chrono::duration<double>(Clock::now() - begin).count();
  };
  auto config = given;
  try {
    const auto meta = read_checkpoint_meta(config.train.segmenter, seg::kSegmenterModel);
    config.model.segmenter = seg::SegmenterConfig::from_json(meta.config).model;
  } catch (const Error&) {
    // No segmenter checkpoint: the config's own segmenter sizes.
  }
  const int R = config.model.segmenter.resolution, A = config.model.num_actions;
  torch::manual_seed(0);
  std::mt19937_64 rng(0);
  auto generator = at::detail::createCPUGenerator(1);
  // A synthetic episode: random frames, a 4x4 grid of category blocks per frame.
  auto make_trajectory = [&](int steps) {
    Trajectory t;
    t.width = t.height = R;
    t.num_actions = A;
    t.goal_category = 3;
    auto rgb = torch::randint(0, 256, {steps, R, R, 3}).to(torch::kUInt8).contiguous();
    auto blocks = torch::randint(1, 9, {steps, 4, 4}).mul(3).to(torch::kUInt8);
    auto semantic = blocks.repeat_interleave(R / 4, 1).repeat_interleave(R / 4, 2).contiguous();
    auto depth = torch::rand({steps, R, R}).mul(5).contiguous();
    std::vector<float> probs(static_cast<std::size_t>(A), 1.f / static_cast<float>(A));
    const std::size_t px = static_cast<std::size_t>(R) * R;
    for (int s = 0; s < steps; ++s)
      t.add_step(rgb.data_ptr<std::uint8_t>() + s * px * 3, depth.data_ptr<float>() + s * px,
                 semantic.data_ptr<std::uint8_t>() + s * px, 1, s == 0 ? -1 : 1, s, probs.data(), 0.f, 0.f);
    return t;
  };

  // Latency: the model with a 64-step context, so the history at t = 64 is whole.
  auto latency_model = config.model;
  latency_model.context_steps = std::max(64, latency_model.context_steps);
  SegDTNet net(latency_model);
  net->to(device);
  net->eval();
  const int longest = 64;
  const auto episode = make_trajectory(longest + 1);
  const Batch all = make_batch({{&episode, 0, longest + 1}}, 0.f, rng, device);
  nlohmann::json latency = nlohmann::json::array();
  {
    torch::NoGradGuard no_grad;
    const auto pixels = net->frame_features(all.in.images);
    auto frame = [&](int s) {
      seg::PixelDecoderOutput one{pixels.mask_features.slice(0, s, s + 1), {}};
      for (const auto& m : pixels.multi_scale) one.multi_scale.push_back(m.slice(0, s, s + 1));
      FrameInputs in{all.in.images.slice(0, s, s + 1), all.in.depth.slice(0, s, s + 1), all.in.category.slice(0, s, s + 1),
                     all.in.previous_action.slice(0, s, s + 1), all.in.timestep.slice(0, s, s + 1)};
      return std::make_pair(one, in);
    };
    // Tokens of every step, as an uncached implementation would keep them.
    const int S1 = latency_model.slots_per_step() - 1, d = latency_model.d_model, Q = latency_model.queries;
    auto tokens = net->observation_tokens(pixels, all.in);
    KVCache cache;
    int done = 0;
    for (int t : {1, 16, 64}) {
      while (done < t - 1) {
        auto [one, in] = frame(done);
        net->step(one, in, cache);
        ++done;
      }
      auto [one, in] = frame(t - 1);
      std::vector<double> cached, uncached;
      for (int r = 0; r < 2 + repeats; ++r) {
        KVCache copy = cache;
        auto begin = Clock::now();
        net->step(one, in, copy);
        if (r >= 2) cached.push_back(1000 * seconds_since(begin));
        begin = Clock::now();
        KVCache fresh;
        const auto l1 = net->layout(0, t, false);
        auto pass1 = net->transformer(tokens.slice(0, 0, t).reshape({1, t * S1, d}), l1.position, l1.step, l1.is_mask, fresh);
        auto queries = pass1.view({t, S1, d}).slice(0, t - 1, t).slice(1, latency_model.query_slot(), latency_model.query_slot() + Q);
        auto mask = SegDTNetImpl::goal_masks_of(net->segment(queries, one), in.category, R);
        auto mask_tokens = net->mask_tokens(mask, in);
        if (t > 1)
          mask_tokens = torch::cat({net->mask_tokens(all.ground_truth_masks.slice(0, 0, t - 1),
                                                     FrameInputs{{}, all.in.depth.slice(0, 0, t - 1), all.in.category.slice(0, 0, t - 1),
                                                                 {}, all.in.timestep.slice(0, 0, t - 1)}),
                                    mask_tokens});
        const auto l2 = net->layout(0, t, true);
        net->heads(net->transformer(mask_tokens.unsqueeze(0), l2.position, l2.step, l2.is_mask, fresh));
        if (r >= 2) uncached.push_back(1000 * seconds_since(begin));
      }
      std::sort(cached.begin(), cached.end());
      std::sort(uncached.begin(), uncached.end());
      const double c = cached[cached.size() / 2], u = uncached[uncached.size() / 2];
      latency.push_back({{"t", t}, {"tokens", t * latency_model.slots_per_step()}, {"cached_ms", c}, {"uncached_ms", u},
                         {"speedup", u / c}});
    }
  }

  // Offline training steps/s: batches of config.train.batch windows of context_steps steps.
  SegDTNet train_net(config.model);
  train_net->to(device);
  train_net->train();
  auto [optimizer, factors] = make_optimizer(*train_net, config.train);
  const auto long_episode = make_trajectory(config.model.context_steps);
  std::vector<Window> windows(static_cast<std::size_t>(config.train.batch), Window{&long_episode, 0, config.model.context_steps});
  const Batch batch = make_batch(windows, config.train.ground_truth_mask_fraction, rng, device);
  double train_s = 0;
  for (int i = 0; i < 1 + train_steps; ++i) {
    const auto begin = Clock::now();
    auto terms = training_loss(*train_net, batch, config.loss, rng, generator);
    optimizer->zero_grad();
    terms.total.backward();
    optimizer->step();
    if (i > 0) train_s += seconds_since(begin);
  }
  long long parameters = 0, trainable = 0;
  for (const auto& p : train_net->parameters()) {
    parameters += p.numel();
    if (p.requires_grad()) trainable += p.numel();
  }
  return {{"threads", runtime.intra_op_threads},
          {"device", device.str()},
          {"resolution", R},
          {"d_model", config.model.d_model},
          {"layers", config.model.layers},
          {"tokens_per_step", config.model.slots_per_step()},
          {"latency_context_steps", latency_model.context_steps},
          {"step_latency", latency},
          {"parameters", parameters},
          {"trainable_parameters", trainable},
          {"train_batch", config.train.batch},
          {"train_window_steps", config.model.context_steps},
          {"train_steps", train_steps},
          {"train_steps_per_s", train_s > 0 ? train_steps / train_s : 0.0},
          {"train_frames_per_s", train_s > 0 ? train_steps * config.train.batch * config.model.context_steps / train_s : 0.0}};
}

}  // namespace segnav::models::segdt
