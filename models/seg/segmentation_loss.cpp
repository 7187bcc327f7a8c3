#include "models/seg/segmentation_loss.h"

#include <cmath>

#include "models/seg/hungarian.h"

namespace segnav::models::seg {
namespace {

namespace F = torch::nn::functional;

torch::Tensor uniform_points(int64_t n, int64_t count, torch::Generator& generator, const torch::Device& device) {
  return torch::rand({n, count, 2}, generator, torch::TensorOptions().dtype(torch::kFloat)).to(device);
}

// [Q, M] pairwise costs between predicted mask logits [Q, P] and targets [M, P].
torch::Tensor pairwise_bce_cost(const torch::Tensor& logits, const torch::Tensor& targets) {
  const auto points = static_cast<double>(logits.size(1));
  auto positive = F::softplus(-logits), negative = F::softplus(logits);  // BCE against 1 and against 0
  return (positive.mm(targets.t()) + negative.mm((1 - targets).t())) / points;
}

torch::Tensor pairwise_dice_cost(const torch::Tensor& logits, const torch::Tensor& targets) {
  auto p = logits.sigmoid();
  auto numerator = 2 * p.mm(targets.t());
  auto denominator = p.sum(-1).unsqueeze(1) + targets.sum(-1).unsqueeze(0);
  return 1 - (numerator + 1) / (denominator + 1);
}

}  // namespace

SemanticTargets make_targets(const torch::Tensor& semantic) {
  SemanticTargets t;
  const auto cpu = semantic.to(torch::kCPU);
  for (int64_t b = 0; b < semantic.size(0); ++b) {
    auto counts = torch::bincount(cpu[b].flatten().to(torch::kLong), {}, 64);
    std::vector<int64_t> ids;
    auto c = counts.accessor<int64_t, 1>();
    for (int64_t id = 1; id <= kSemanticClasses; ++id)
      if (c[id] > 0) ids.push_back(id);
    auto id_tensor = torch::tensor(ids, torch::kLong).to(semantic.device());
    t.labels.push_back(id_tensor - 1);
    t.masks.push_back((semantic[b].to(torch::kLong).unsqueeze(0) == id_tensor.view({-1, 1, 1})).to(torch::kFloat));
  }
  return t;
}

torch::Tensor point_sample(const torch::Tensor& input, const torch::Tensor& points) {
  auto grid = (2 * points - 1).unsqueeze(2);  // [N, P, 1, 2]
  auto out = F::grid_sample(input, grid, F::GridSampleFuncOptions().mode(torch::kBilinear).align_corners(false));
  return out.squeeze(3);
}

torch::Tensor uncertain_points(const torch::Tensor& logits, int count, float oversample_ratio, float importance_ratio,
                               torch::Generator& generator) {
  torch::NoGradGuard no_grad;
  const auto n = logits.size(0);
  const auto candidates_count = static_cast<int64_t>(std::ceil(count * oversample_ratio));
  const auto important = static_cast<int64_t>(importance_ratio * count);
  auto candidates = uniform_points(n, candidates_count, generator, logits.device());
  auto uncertainty = -point_sample(logits, candidates).squeeze(1).abs();  // [N, candidates]
  auto index = std::get<1>(uncertainty.topk(important, 1));
  auto chosen = candidates.gather(1, index.unsqueeze(-1).expand({n, important, 2}));
  return torch::cat({chosen, uniform_points(n, count - important, generator, logits.device())}, 1);
}

torch::Tensor sigmoid_bce_loss(const torch::Tensor& logits, const torch::Tensor& targets, double num_masks) {
  auto per_point = F::binary_cross_entropy_with_logits(
      logits, targets, F::BinaryCrossEntropyWithLogitsFuncOptions().reduction(torch::kNone));
  return per_point.mean(1).sum() / num_masks;
}

torch::Tensor dice_loss(const torch::Tensor& logits, const torch::Tensor& targets, double num_masks) {
  auto p = logits.sigmoid();
  auto numerator = 2 * (p * targets).sum(-1);
  auto denominator = p.sum(-1) + targets.sum(-1);
  return (1 - (numerator + 1) / (denominator + 1)).sum() / num_masks;
}

std::vector<std::pair<int, int>> match_queries(const torch::Tensor& class_logits, const torch::Tensor& mask_logits,
                                               const torch::Tensor& labels, const torch::Tensor& masks,
                                               const SegmenterLossConfig& config, torch::Generator& generator) {
  torch::NoGradGuard no_grad;
  const auto queries = class_logits.size(0);
  auto targets = labels.size(0);
  if (targets == 0) return {};
  // More categories than queries: match the largest masks, leave the rest unmatched.
  torch::Tensor kept = torch::arange(targets, torch::TensorOptions().dtype(torch::kLong).device(labels.device()));
  if (targets > queries) {
    kept = std::get<1>(masks.sum({1, 2}).topk(queries));
    targets = queries;
  }
  auto kept_labels = labels.index_select(0, kept);
  auto kept_masks = masks.index_select(0, kept);
  auto points = uniform_points(1, config.points, generator, mask_logits.device());
  auto predicted = point_sample(mask_logits.unsqueeze(1), points.expand({queries, -1, -1})).squeeze(1);
  auto target = point_sample(kept_masks.unsqueeze(1), points.expand({targets, -1, -1})).squeeze(1);
  auto class_cost = -torch::softmax(class_logits, -1).index_select(1, kept_labels);
  auto cost = config.mask_weight * pairwise_bce_cost(predicted, target) + config.class_weight * class_cost +
              config.dice_weight * pairwise_dice_cost(predicted, target);  // [Q, M]
  auto rows = cost.t().contiguous().to(torch::kCPU, torch::kDouble);
  std::vector<double> values(rows.data_ptr<double>(), rows.data_ptr<double>() + rows.numel());
  const auto assignment = min_cost_assignment(values, static_cast<int>(targets), static_cast<int>(queries));
  auto kept_cpu = kept.to(torch::kCPU);
  std::vector<std::pair<int, int>> pairs;
  for (std::size_t m = 0; m < assignment.size(); ++m)
    pairs.emplace_back(assignment[m], static_cast<int>(kept_cpu[static_cast<int64_t>(m)].item<int64_t>()));
  return pairs;
}

LossTerms segmentation_loss(const DecoderOutput& output, const SemanticTargets& targets,
                            const SegmenterLossConfig& config, torch::Generator& generator) {
  const auto frames = static_cast<int64_t>(targets.labels.size());
  double num_masks = 0;
  for (const auto& l : targets.labels) num_masks += static_cast<double>(l.size(0));
  num_masks = std::max(1.0, num_masks);
  const auto& first = output.class_logits.front();
  auto class_weights = torch::ones({kSemanticClasses + 1}, first.options());
  class_weights[kSemanticClasses] = config.no_object_weight;

  LossTerms terms;
  const std::size_t count = output.class_logits.size();
  for (std::size_t p = config.deep_supervision ? 0 : count - 1; p < count; ++p) {
    const auto& class_logits = output.class_logits[p];  // [B, Q, 41]
    const auto& mask_logits = output.mask_logits[p];    // [B, Q, h, w]
    const auto queries = class_logits.size(1);
    auto target_classes = torch::full({frames, queries}, kSemanticClasses, torch::TensorOptions().dtype(torch::kLong));
    std::vector<torch::Tensor> source_masks, target_masks;
    for (int64_t b = 0; b < frames; ++b) {
      const auto& labels = targets.labels[static_cast<std::size_t>(b)];
      const auto& masks = targets.masks[static_cast<std::size_t>(b)];
      const auto pairs = match_queries(class_logits[b], mask_logits[b], labels, masks, config, generator);
      if (pairs.empty()) continue;
      std::vector<int64_t> q_index, t_index;
      for (const auto& [q, t] : pairs) {
        q_index.push_back(q);
        t_index.push_back(t);
      }
      auto qi = torch::tensor(q_index, torch::kLong), ti = torch::tensor(t_index, torch::kLong);
      target_classes[b].index_put_({qi}, labels.to(torch::kCPU).index_select(0, ti));
      source_masks.push_back(mask_logits[b].index_select(0, qi.to(mask_logits.device())));
      target_masks.push_back(masks.index_select(0, ti.to(masks.device())));
    }
    auto ce = F::cross_entropy(class_logits.flatten(0, 1), target_classes.flatten().to(class_logits.device()),
                               F::CrossEntropyFuncOptions().weight(class_weights));
    auto total = config.class_weight * ce;
    torch::Tensor bce, dice;
    if (!source_masks.empty()) {
      auto src = torch::cat(source_masks).unsqueeze(1);  // [Mtot, 1, h, w]
      auto tgt = torch::cat(target_masks).unsqueeze(1);  // [Mtot, 1, H, W]
      auto points = uncertain_points(src, config.points, config.oversample_ratio, config.importance_sample_ratio, generator);
      auto src_points = point_sample(src, points).squeeze(1);
      torch::Tensor tgt_points;
      {
        torch::NoGradGuard no_grad;
        tgt_points = point_sample(tgt, points).squeeze(1);
      }
      bce = sigmoid_bce_loss(src_points, tgt_points, num_masks);
      dice = dice_loss(src_points, tgt_points, num_masks);
      total = total + config.mask_weight * bce + config.dice_weight * dice;
    }
    terms.total = terms.total.defined() ? terms.total + total : total;
    if (p + 1 == count) {
      terms.class_loss = ce.item<double>();
      terms.mask_loss = bce.defined() ? bce.item<double>() : 0;
      terms.dice = dice.defined() ? dice.item<double>() : 0;
    }
  }
  return terms;
}

}  // namespace segnav::models::seg
