#include "models/segdt/segdt_training.h"

#include <algorithm>
#include <cstring>

#include "models/seg/segmentation_loss.h"
#include "sims/scene/categories.h"

namespace segnav::models::segdt {

using sim::dataset::Trajectory;

Batch make_batch(const std::vector<Window>& windows, float ground_truth_fraction, std::mt19937_64& rng,
                 const torch::Device& device) {
  Batch b;
  b.B = static_cast<int>(windows.size());
  for (const auto& w : windows) b.T = std::max(b.T, w.length);
  const auto& first = *windows.front().trajectory;
  const int64_t H = first.height, W = first.width, A = first.num_actions, N = static_cast<int64_t>(b.B) * b.T;
  const std::size_t px = first.pixels();
  auto rgb = torch::empty({N, H, W, 3}, torch::kUInt8);
  auto depth = torch::empty({N, 1, H, W}, torch::kFloat);
  b.semantic = torch::empty({N, H, W}, torch::kUInt8);
  auto category = torch::empty({N}, torch::kLong), previous = torch::empty({N}, torch::kLong),
       timestep = torch::empty({N}, torch::kLong);
  b.probs = torch::zeros({b.B, b.T, A});
  b.value = torch::zeros({b.B, b.T});
  b.valid = torch::zeros({b.B, b.T}, torch::kBool);
  b.use_ground_truth = torch::zeros({b.B}, torch::kBool);
  std::bernoulli_distribution truth(ground_truth_fraction);
  auto probs = b.probs.accessor<float, 3>();
  auto values = b.value.accessor<float, 2>();
  auto valid = b.valid.accessor<bool, 2>();
  auto use_truth = b.use_ground_truth.accessor<bool, 1>();
  auto categories = category.accessor<int64_t, 1>(), previous_actions = previous.accessor<int64_t, 1>(),
       timesteps = timestep.accessor<int64_t, 1>();
  for (int i = 0; i < b.B; ++i) {
    const auto& w = windows[static_cast<std::size_t>(i)];
    const auto& t = *w.trajectory;
    use_truth[i] = truth(rng);
    for (int k = 0; k < b.T; ++k) {
      const int s = w.start + std::min(k, w.length - 1);
      const auto n = static_cast<int64_t>(i) * b.T + k;
      const auto ss = static_cast<std::size_t>(s);
      std::memcpy(rgb[n].data_ptr<std::uint8_t>(), t.rgb.data() + ss * px * 3, px * 3);
      std::memcpy(depth[n].data_ptr<float>(), t.depth.data() + ss * px, px * sizeof(float));
      std::memcpy(b.semantic[n].data_ptr<std::uint8_t>(), t.semantic.data() + ss * px, px);
      categories[n] = t.goal_category;
      previous_actions[n] = t.previous_action[ss] + 1;
      timesteps[n] = t.step[ss];
      if (k >= w.first_valid && k < w.length) {
        valid[i][k] = true;
        values[i][k] = t.value[ss];
        for (int a = 0; a < A; ++a) probs[i][k][a] = t.probs[ss * static_cast<std::size_t>(A) + static_cast<std::size_t>(a)];
      }
    }
  }
  b.ground_truth_masks = b.semantic.to(torch::kLong).eq(category.view({-1, 1, 1})).to(torch::kFloat).to(device);
  b.in = {seg::normalise_rgb(rgb.to(device)), depth.to(device), category.to(device), previous.to(device),
          timestep.to(device)};
  b.semantic = b.semantic.to(device);
  b.probs = b.probs.to(device);
  b.value = b.value.to(device);
  b.valid = b.valid.to(device);
  b.use_ground_truth = b.use_ground_truth.to(device);
  return b;
}

std::vector<std::vector<std::size_t>> length_groups(const std::vector<Trajectory>& trajectories, int batch) {
  const std::size_t n = trajectories.size(), b = std::min<std::size_t>(n, static_cast<std::size_t>(batch));
  std::vector<std::size_t> order(n);
  for (std::size_t i = 0; i < n; ++i) order[i] = i;
  std::stable_sort(order.begin(), order.end(),
                   [&](std::size_t x, std::size_t y) { return trajectories[x].steps() < trajectories[y].steps(); });
  std::vector<std::vector<std::size_t>> groups(n);
  for (std::size_t rank = 0; rank < n; ++rank) {
    const std::size_t first = std::min(rank > b / 2 ? rank - b / 2 : 0, n - b);
    auto& g = groups[order[rank]];
    g.assign(order.begin() + static_cast<std::ptrdiff_t>(first), order.begin() + static_cast<std::ptrdiff_t>(first + b));
    while (g.size() < static_cast<std::size_t>(batch)) g.push_back(g[g.size() % b]);  // fewer trajectories than a batch
  }
  return groups;
}

torch::Tensor mask_ious(const torch::Tensor& a, const torch::Tensor& b) {
  auto inter = (a * b).sum({1, 2}), uni = ((a + b) > 0).to(torch::kFloat).sum({1, 2});
  return torch::where(uni > 0, inter / uni.clamp_min(1), torch::full_like(uni, -1));
}

double mean_of_valid(const torch::Tensor& iou) {
  auto ok = iou.ge(0);
  return ok.any().item<bool>() ? iou.masked_select(ok).mean().item<double>() : 0.0;
}

LossTerms training_loss(SegDTNetImpl& net, const Batch& b, const SegDTLossConfig& config, std::mt19937_64& rng,
                        torch::Generator& generator, const ExtraLoss& extra) {
  auto out = net.forward_sequence(b.in, b.B, b.T, b.ground_truth_masks, b.use_ground_truth);
  const auto valid = b.valid.to(torch::kFloat);
  const auto count = valid.sum().clamp_min(1);
  auto action = soft_cross_entropy(out.logits, b.probs, b.valid);
  auto value = masked_mse(out.value, b.value, b.valid);
  LossTerms terms;
  terms.total = config.action_weight * action + config.value_weight * value;
  if (extra) terms.total = terms.total + extra(out);
  // The segmentation loss on a random subset of the valid frames bounds the decoder's cost.
  const auto valid_rows = b.valid.flatten().nonzero().squeeze(1).cpu().contiguous();
  std::vector<int64_t> frames(valid_rows.data_ptr<int64_t>(), valid_rows.data_ptr<int64_t>() + valid_rows.numel());
  std::shuffle(frames.begin(), frames.end(), rng);
  frames.resize(std::min<std::size_t>(frames.size(), static_cast<std::size_t>(config.seg_frames)));
  if (config.segmentation_weight > 0 && !frames.empty()) {
    auto idx = torch::tensor(frames, torch::kLong).to(out.query_tokens.device());
    seg::PixelDecoderOutput pixels{out.pixels.mask_features.index_select(0, idx), {}};
    for (const auto& m : out.pixels.multi_scale) pixels.multi_scale.push_back(m.index_select(0, idx));
    const auto decoded = net.segment(out.query_tokens.index_select(0, idx), pixels);
    const auto seg_terms = seg::segmentation_loss(decoded, seg::make_targets(b.semantic.index_select(0, idx)), config.seg,
                                                  generator);
    terms.total = terms.total + config.segmentation_weight * seg_terms.total;
    terms.segmentation = seg_terms.total.item<double>();
  }
  terms.goal_masks = out.goal_masks.detach();
  terms.action = action.item<double>();
  terms.value = value.item<double>();
  auto agree = out.logits.argmax(-1).eq(b.probs.argmax(-1)).to(torch::kFloat);
  terms.accuracy = ((agree * valid).sum() / count).item<double>();
  // The predicted masks' IoU (on the sequences that read them).
  auto predicted_rows = b.use_ground_truth.logical_not().repeat_interleave(b.T) & b.valid.flatten();
  if (predicted_rows.any().item<bool>()) {
    auto rows = predicted_rows.nonzero().squeeze(1);
    terms.goal_iou = mean_of_valid(mask_ious(out.goal_masks.index_select(0, rows), b.ground_truth_masks.index_select(0, rows)));
  }
  return terms;
}

SegDTPreview preview_of(const Batch& b, const LossTerms& terms, const Window& window, long long step) {
  const auto& t = *window.trajectory;
  SegDTPreview p;
  p.step = step;
  p.width = t.width;
  p.height = t.height;
  p.goal = std::string(sim::category_info(static_cast<sim::CategoryId>(t.goal_category)).name);
  const std::size_t px = t.pixels(), s = static_cast<std::size_t>(window.start);
  p.rgb.assign(t.rgb.begin() + static_cast<std::ptrdiff_t>(s * px * 3), t.rgb.begin() + static_cast<std::ptrdiff_t>((s + 1) * px * 3));
  auto bytes = [&](const torch::Tensor& mask) {
    auto m = mask.gt(0.5).to(torch::kUInt8).cpu().contiguous();
    return std::vector<std::uint8_t>(m.data_ptr<std::uint8_t>(), m.data_ptr<std::uint8_t>() + m.numel());
  };
  p.truth = bytes(b.ground_truth_masks[0]);
  p.predicted = bytes(terms.goal_masks[0]);
  std::size_t both = 0, either = 0;
  for (std::size_t i = 0; i < px; ++i) {
    both += p.truth[i] && p.predicted[i];
    either += p.truth[i] || p.predicted[i];
  }
  p.iou = either ? static_cast<double>(both) / static_cast<double>(either) : -1;
  return p;
}

bool exempt_from_decay(const std::string& name, const torch::Tensor& p) {
  return p.dim() <= 1 || name.find("query_") != std::string::npos || name.find("level_embedding") != std::string::npos ||
         name.rfind("timestep", 0) == 0 || name.rfind("slot", 0) == 0 || name.rfind("queries", 0) == 0 ||
         name.rfind("category", 0) == 0 || name.rfind("previous_action", 0) == 0;
}

std::pair<std::unique_ptr<torch::optim::AdamW>, std::vector<double>> make_optimizer(SegDTNetImpl& net,
                                                                                   const SegDTTrainConfig& t) {
  std::vector<torch::Tensor> groups[4];  // new/decoder x decay/exempt
  for (const auto& p : net.named_parameters()) {
    if (!p.value().requires_grad()) continue;
    const bool decoder = p.key().rfind("decoder.", 0) == 0;
    groups[2 * decoder + exempt_from_decay(p.key(), p.value())].push_back(p.value());
  }
  std::vector<torch::optim::OptimizerParamGroup> param_groups;
  std::vector<double> factors;
  for (int g = 0; g < 4; ++g) {
    if (groups[g].empty()) continue;
    const double factor = g >= 2 ? t.decoder_lr_scale : 1.0;
    auto options = torch::optim::AdamWOptions(t.lr * factor).betas({t.beta1, t.beta2}).weight_decay(g % 2 ? 0 : t.weight_decay);
    param_groups.emplace_back(groups[g], std::make_unique<torch::optim::AdamWOptions>(options));
    factors.push_back(factor);
  }
  return {std::make_unique<torch::optim::AdamW>(param_groups, torch::optim::AdamWOptions(t.lr)), factors};
}
LearnedParameters learned_parameters(SegDTNetImpl& net) {
  LearnedParameters out;
  for (const auto& p : net.named_parameters())
    if (p.value().requires_grad()) (p.key().rfind("decoder.", 0) == 0 ? out.decoder : out.rest).push_back(p.value());
  return out;
}

}  // namespace segnav::models::segdt
