// Mask2Former's training objective for semantic segmentation: every category present in a frame
// is one target mask; targets are matched one-to-one to queries by the Hungarian method (cost =
// class + mask BCE + Dice, on shared random points), then cross-entropy over all queries (the
// unmatched ones learn "no object", weighted 0.1) plus BCE and Dice of the matched masks on points
// drawn by importance sampling, normalised by the number of target masks. With deep supervision
// every decoder layer's prediction gets the same loss.
#pragma once

#include <torch/torch.h>

#include <vector>

#include "models/seg/segmenter.h"

namespace segnav::models::seg {

struct SemanticTargets {
  std::vector<torch::Tensor> labels;  // per frame: [M] int64 class indices 0..39
  std::vector<torch::Tensor> masks;   // per frame: [M, H, W] float 0/1
};

// semantic: [B, H, W] uint8 mpcat40 ids; void (0) and unlabeled (41) become no target.
SemanticTargets make_targets(const torch::Tensor& semantic);

// Matched (query, target) pairs of one frame. class_logits [Q, 41], mask_logits [Q, h, w],
// labels [M], masks [M, H, W]. When a frame has more targets than queries, the largest masks win.
std::vector<std::pair<int, int>> match_queries(const torch::Tensor& class_logits, const torch::Tensor& mask_logits,
                                               const torch::Tensor& labels, const torch::Tensor& masks,
                                               const SegmenterLossConfig& config, torch::Generator& generator);

// Values at normalised coordinates (x, y in [0, 1]) by bilinear interpolation: input [N, C, H, W],
// points [N, P, 2] -> [N, C, P] (Mask2Former's point_sample).
torch::Tensor point_sample(const torch::Tensor& input, const torch::Tensor& points);

// Mask2Former's importance sampling: of oversample_ratio x count uniform candidates, the
// importance_ratio x count most uncertain (|logit| smallest) plus uniform ones. logits [N, 1, h, w].
torch::Tensor uncertain_points(const torch::Tensor& logits, int count, float oversample_ratio, float importance_ratio,
                               torch::Generator& generator);

// Per-mask losses averaged over points, summed and divided by num_masks. logits, targets: [M, P].
torch::Tensor sigmoid_bce_loss(const torch::Tensor& logits, const torch::Tensor& targets, double num_masks);
torch::Tensor dice_loss(const torch::Tensor& logits, const torch::Tensor& targets, double num_masks);

struct LossTerms {
  torch::Tensor total;          // weighted sum over every supervised prediction
  double class_loss = 0;        // the last layer's unweighted terms, for logs
  double mask_loss = 0;
  double dice = 0;
};

LossTerms segmentation_loss(const DecoderOutput& output, const SemanticTargets& targets,
                            const SegmenterLossConfig& config, torch::Generator& generator);

}  // namespace segnav::models::seg
