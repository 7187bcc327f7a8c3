// What SegDT's two training phases share: batches of trajectory windows as tensors, Eq. 1's loss
// (imitation of the teacher's action distribution and value plus Mask2Former's segmentation loss)
// with room for a phase's own term, the AdamW set-up of §5.1, and the live preview of a batch.
#pragma once

#include <torch/torch.h>

#include <functional>
#include <memory>
#include <random>
#include <utility>
#include <vector>

#include "models/segdt/segdt.h"
#include "models/segdt/segdt_trainer.h"
#include "sims/dataset/trajectory_data.h"

namespace segnav::models::segdt {

// B windows of trajectories as tensors; steps past a window's end repeat its last frame and are
// not valid, nor are the steps before its first_valid (context only).
struct Batch {
  int B = 0, T = 0;
  FrameInputs in;
  torch::Tensor semantic;            // [N, R, R] uint8
  torch::Tensor ground_truth_masks;  // [N, R, R] float
  torch::Tensor probs;               // [B, T, A]
  torch::Tensor value;               // [B, T]
  torch::Tensor valid;               // [B, T] bool
  torch::Tensor use_ground_truth;    // [B] bool
};

struct Window {
  const sim::dataset::Trajectory* trajectory;
  int start, length;
  int first_valid = 0;  // window steps before this one are context: no loss on them
};

Batch make_batch(const std::vector<Window>& windows, float ground_truth_fraction, std::mt19937_64& rng,
                 const torch::Device& device);

// For each trajectory, the `batch` trajectories nearest to it in length, itself included: a window
// of neighbours in length order, centred on it where the ends allow (repeating some when there are
// fewer trajectories than a batch). Batches of similar lengths pad little.
std::vector<std::vector<std::size_t>> length_groups(const std::vector<sim::dataset::Trajectory>& trajectories, int batch);

// Per-frame IoU of binary masks [N, R, R]; -1 where both are empty. The mean of the others.
torch::Tensor mask_ious(const torch::Tensor& a, const torch::Tensor& b);
double mean_of_valid(const torch::Tensor& iou);

struct LossTerms {
  torch::Tensor total;
  double action = 0, value = 0, segmentation = 0, accuracy = 0, goal_iou = 0;
  torch::Tensor goal_masks;  // [N, R, R] the masks the mask tokens read
};

// A phase's own term on the sequence output (the online phase's PPO surrogate), added to the total.
using ExtraLoss = std::function<torch::Tensor(const SequenceOutput&)>;

// SegDT Eq. 1 on a batch: action_weight x cross-entropy to batch.probs + value_weight x MSE to
// batch.value + segmentation_weight x Eq. 2 on seg_frames random valid frames (+ extra).
LossTerms training_loss(SegDTNetImpl& net, const Batch& b, const SegDTLossConfig& config, std::mt19937_64& rng,
                        torch::Generator& generator, const ExtraLoss& extra = {});

// The batch's first frame: its RGB, true goal mask and the mask the model read.
SegDTPreview preview_of(const Batch& b, const LossTerms& terms, const Window& window, long long step);

// AdamW (SegDT §5.1) over the trainable parameters; the decoder at decoder_lr_scale. Returns the
// optimiser and each group's factor of the base learning rate.
std::pair<std::unique_ptr<torch::optim::AdamW>, std::vector<double>> make_optimizer(SegDTNetImpl& net,
                                                                                   const SegDTTrainConfig& t);

// The parameters the optimiser updates, split as they are clipped: the decoder's (from the
// segmentation loss, an order of magnitude larger than the action loss) and the rest.
struct LearnedParameters {
  std::vector<torch::Tensor> rest, decoder;
};
LearnedParameters learned_parameters(SegDTNetImpl& net);

}  // namespace segnav::models::segdt
