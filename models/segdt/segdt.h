// SegDT, the segmenting decision transformer (SegDT §4): per step t the observation becomes
// tokens — the previous action, image tokens from the coarsest pixel-decoder map, depth, the goal
// category, N segmentation query tokens — and a causal GPT runs over {o_0, a_0, ..., o_t}.
// Pass 1: the query tokens' outputs are the input queries of Mask2Former's decoder on frame t's
// multi-scale maps, which predicts frame t's masks; the goal category's mask is embedded as the
// observation's last token. Pass 2: that token, attending to the whole history, feeds the actor
// and critic heads.
//
// The two passes share one key/value cache: no token but a goal-mask token attends to a goal-mask
// token, so pass 1 never depends on a pass-2 result and a whole sequence is two batched calls in
// training, while an episode step costs O(t) at inference and equals the full forward while the
// episode fits the context (the default context is a whole episode).
#pragma once

#include <torch/torch.h>

#include <vector>

#include "models/seg/segmenter.h"
#include "models/segdt/segdt_config.h"

namespace segnav::models::segdt {

// Keys and values of the tokens seen so far, per layer, with each token's order position, step
// and kind. Batch-major [B, heads, L, head_dim]; all B sequences share positions.
struct KVCache {
  std::vector<torch::Tensor> keys, values;
  torch::Tensor position;  // [L] int64
  torch::Tensor step;      // [L] int64
  torch::Tensor is_mask;   // [L] bool
  int64_t length() const { return position.defined() ? position.size(0) : 0; }
  void clear();
  // Drops every token of a step before `first_step` (the context window slides).
  void drop_before(int64_t first_step);
};

// Per-frame inputs of N frames (training: N = B * T, batch-major).
struct FrameInputs {
  torch::Tensor images;           // [N, 3, R, R] normalised RGB (seg::normalise_rgb)
  torch::Tensor depth;            // [N, 1, R, R] metres
  torch::Tensor category;         // [N] int64 mpcat40 goal id
  torch::Tensor previous_action;  // [N] int64: previous action + 1, 0 at an episode start
  torch::Tensor timestep;         // [N] int64 episode step
};

struct SequenceOutput {
  torch::Tensor logits;        // [B, T, A]
  torch::Tensor value;         // [B, T]
  torch::Tensor query_tokens;  // [B * T, Q, d]: pass-1 outputs of the query tokens
  seg::PixelDecoderOutput pixels;  // frozen features of the N frames
  torch::Tensor goal_masks;    // [B * T, R, R] float: the masks the mask tokens read
};

struct StepOutput {
  torch::Tensor logits;     // [A]
  torch::Tensor value;      // scalar
  torch::Tensor semantic;   // [R, R] uint8 mpcat40 ids of frame t (undefined when masks were given)
  torch::Tensor goal_mask;  // [R, R] float: the mask the mask token read
};

class SegDTNetImpl : public torch::nn::Module {
 public:
  explicit SegDTNetImpl(const SegDTModelConfig& config);
  const SegDTModelConfig& config() const { return config_; }

  // The frozen backbone and pixel decoder (no gradients).
  seg::PixelDecoderOutput frame_features(const torch::Tensor& images);
  // Pass-1 tokens of N frames: [N, slots_per_step - 1, d].
  torch::Tensor observation_tokens(const seg::PixelDecoderOutput& pixels, const FrameInputs& in);
  // Goal-mask tokens of N frames from binary masks [N, R, R]: [N, d].
  torch::Tensor mask_tokens(const torch::Tensor& masks, const FrameInputs& in);
  // The GPT over new tokens x [B, n, d] at order positions `position` [n] (steps `step` [n],
  // kinds `is_mask` [n]) after the cached ones; appends them to the cache. Returns [B, n, d].
  torch::Tensor transformer(const torch::Tensor& x, const torch::Tensor& position, const torch::Tensor& step,
                            const torch::Tensor& is_mask, KVCache& cache);
  // The decoder on frames' maps, conditioned on their query-token outputs [N, Q, d].
  seg::DecoderOutput segment(const torch::Tensor& query_tokens, const seg::PixelDecoderOutput& pixels);
  // Binary goal masks [N, R, R] from decoder output (semantic inference, goal category's pixels).
  static torch::Tensor goal_masks_of(const seg::DecoderOutput& out, const torch::Tensor& category, int resolution);
  std::pair<torch::Tensor, torch::Tensor> heads(const torch::Tensor& h);  // logits [.., A], value [..]

  // B sequences of T steps (frames batch-major). `ground_truth_masks` [B * T, R, R] float is used
  // for the sequences where use_ground_truth [B] is true (and everywhere when it is undefined
  // and masks are given); the rest read the pass-1 prediction.
  SequenceOutput forward_sequence(const FrameInputs& in, int B, int T, const torch::Tensor& ground_truth_masks,
                                  const torch::Tensor& use_ground_truth);

  // One episode step with the cache (batch 1): pixels and inputs of frame t (in.timestep = t);
  // steps older than the context leave the cache first. ground_truth_mask [1, R, R], when
  // defined, replaces the prediction (and the decoder is not run).
  StepOutput step(const seg::PixelDecoderOutput& pixels, const FrameInputs& in, KVCache& cache,
                  const torch::Tensor& ground_truth_mask = {});

  // Order positions, steps and kinds of the tokens of steps [first_step, first_step + T): the
  // pass-1 tokens (step-major, slot order) or the goal-mask tokens.
  struct TokenLayout {
    torch::Tensor position, step, is_mask;
  };
  TokenLayout layout(int64_t first_step, int64_t T, bool mask_tokens) const;

  // The backbone and pixel decoder stay in eval mode (frozen batch-norm statistics).
  void train(bool on = true) override;

  seg::ResNetBackbone backbone{nullptr};
  seg::PixelDecoder pixel_decoder{nullptr};
  seg::MaskedDecoder decoder{nullptr};

 private:
  SegDTModelConfig config_;
  torch::nn::Linear image_projection_{nullptr}, query_projection_{nullptr};
  torch::Tensor query_mix_;  // [decoder queries, Q]; query_path "offset" only
  torch::nn::Sequential depth_encoder_{nullptr}, mask_encoder_{nullptr};
  torch::nn::Linear depth_fc_{nullptr}, mask_fc_{nullptr};
  torch::nn::Embedding category_{nullptr}, action_{nullptr}, timestep_{nullptr}, slot_{nullptr}, queries_{nullptr};
  std::vector<torch::nn::LayerNorm> attention_norm_, ffn_norm_;
  std::vector<torch::nn::Linear> qkv_, attention_out_;
  std::vector<torch::nn::Sequential> ffn_;
  torch::nn::LayerNorm final_norm_{nullptr};
  torch::nn::Sequential actor_{nullptr}, critic_{nullptr};
};
TORCH_MODULE(SegDTNet);

// SegDT Eq. 1's imitation terms, averaged over the valid steps ([B, T] bool): cross-entropy of
// logits [B, T, A] to the teacher's distribution probs [B, T, A], and the squared error of values.
torch::Tensor soft_cross_entropy(const torch::Tensor& logits, const torch::Tensor& probs, const torch::Tensor& valid);
torch::Tensor masked_mse(const torch::Tensor& predicted, const torch::Tensor& target, const torch::Tensor& valid);

// Copies the segmenter's backbone, pixel decoder and decoder parameters (by name) into SegDT.
void load_segmenter_modules(SegDTNetImpl& net, seg::SegmenterNetImpl& segmenter);

}  // namespace segnav::models::segdt
