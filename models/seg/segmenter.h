// The single-frame segmenter: Mask2Former's structure, scaled down. Three separable modules,
// because SegDT reuses them (the 1/32 map becomes its image tokens, the queries pass through its
// transformer):
//   ResNetBackbone   RGB -> res2..res5 (strides s, 2s, 4s, 8s; s = the stem stride)
//   PixelDecoder     FPN over res2..res5 -> per-pixel mask features (stride s) and the three
//                    coarser maps (1/32, 1/16, 1/8 of a stride-4 network) for the decoder
//   MaskedDecoder    learnable queries; per layer masked cross-attention on one map (cycling
//                    coarse to fine), self-attention, FFN; class and mask heads after every layer
// Semantic inference combines query class probabilities and masks into a per-pixel category map.
#pragma once

#include <torch/torch.h>

#include <vector>

#include "models/seg/segmenter_config.h"

namespace segnav::models::seg {

class ResNetBackboneImpl : public torch::nn::Module {
 public:
  explicit ResNetBackboneImpl(const SegmenterModelConfig& config);
  // images: [B, 3, H, W] float, normalised (see normalise_rgb). Returns res2..res5.
  std::vector<torch::Tensor> forward(const torch::Tensor& images);
  const std::vector<int>& channels() const { return channels_; }

 private:
  torch::nn::Sequential stem_{nullptr};
  std::vector<torch::nn::Sequential> stages_;
  std::vector<int> channels_;
};
TORCH_MODULE(ResNetBackbone);

struct PixelDecoderOutput {
  torch::Tensor mask_features;             // [B, mask_dim, H/s, W/s]
  std::vector<torch::Tensor> multi_scale;  // coarse to fine: res5, res4, res3 levels, [B, pixel_dim, h, w]
};

class PixelDecoderImpl : public torch::nn::Module {
 public:
  PixelDecoderImpl(const std::vector<int>& in_channels, const SegmenterModelConfig& config);
  PixelDecoderOutput forward(const std::vector<torch::Tensor>& features);

 private:
  std::vector<torch::nn::Sequential> lateral_, output_;
  torch::nn::Conv2d mask_projection_{nullptr};
};
TORCH_MODULE(PixelDecoder);

// Multi-head attention on sequence-first tensors ([L, B, D]) with an optional per-head boolean
// mask [B * heads, L, S] (true = may not attend); libtorch's module takes only a 2-D mask.
class AttentionImpl : public torch::nn::Module {
 public:
  AttentionImpl(int dim, int heads);
  torch::Tensor forward(const torch::Tensor& query, const torch::Tensor& key, const torch::Tensor& value,
                        const torch::Tensor& blocked = {});

 private:
  int heads_;
  torch::nn::Linear q_{nullptr}, k_{nullptr}, v_{nullptr}, out_{nullptr};
};
TORCH_MODULE(Attention);

struct DecoderOutput {
  std::vector<torch::Tensor> class_logits;  // per prediction (initial queries, then each layer): [B, Q, 41]
  std::vector<torch::Tensor> mask_logits;   // per prediction: [B, Q, H/s, W/s]
  torch::Tensor queries;                    // the last layer's query embeddings, [B, Q, hidden_dim]
};

class MaskedDecoderImpl : public torch::nn::Module {
 public:
  MaskedDecoderImpl(int in_channels, const SegmenterModelConfig& config);
  // The decoder's input queries are its learned query features, unless query_features
  // [B, Q, hidden_dim] replace them (SegDT's query tokens, Mask2Former's decoder input);
  // query_offset [B, Q, hidden_dim], when given, is added to them (SegDT's earlier conditioning).
  DecoderOutput forward(const PixelDecoderOutput& pixels, const torch::Tensor& query_offset = {},
                        const torch::Tensor& query_features = {});

 private:
  struct Heads {
    torch::Tensor class_logits, mask_logits, attention_mask;
  };
  // Class and mask predictions of `queries` [Q, B, D], and the cross-attention mask for a map of
  // `size`: a query attends only where its current mask is above 0.5.
  Heads predict(const torch::Tensor& queries, const torch::Tensor& mask_features, c10::IntArrayRef size);

  SegmenterModelConfig config_;
  std::vector<torch::nn::Conv2d> input_projection_;
  torch::nn::Embedding level_embedding_{nullptr}, query_features_{nullptr}, query_positions_{nullptr};
  std::vector<Attention> cross_attention_, self_attention_;
  std::vector<torch::nn::LayerNorm> cross_norm_, self_norm_, ffn_norm_;
  std::vector<torch::nn::Sequential> ffn_;
  torch::nn::LayerNorm decoder_norm_{nullptr};
  torch::nn::Linear class_head_{nullptr};
  torch::nn::Sequential mask_head_{nullptr};
};
TORCH_MODULE(MaskedDecoder);

struct SegmenterOutput {
  DecoderOutput decoder;
  PixelDecoderOutput pixels;
  std::vector<torch::Tensor> backbone;  // res2..res5
  const torch::Tensor& class_logits() const { return decoder.class_logits.back(); }
  const torch::Tensor& mask_logits() const { return decoder.mask_logits.back(); }
};

class SegmenterNetImpl : public torch::nn::Module {
 public:
  explicit SegmenterNetImpl(const SegmenterModelConfig& config);
  // images: [B, 3, R, R] float from normalise_rgb.
  SegmenterOutput forward(const torch::Tensor& images);
  const SegmenterModelConfig& config() const { return config_; }

  ResNetBackbone backbone{nullptr};
  PixelDecoder pixel_decoder{nullptr};
  MaskedDecoder decoder{nullptr};

 private:
  SegmenterModelConfig config_;
};
TORCH_MODULE(SegmenterNet);

// uint8 RGB [B, H, W, 3] -> float [B, 3, H, W] with ImageNet mean and deviation removed.
torch::Tensor normalise_rgb(const torch::Tensor& rgb_hwc);

// Mask2Former's semantic inference: sum over queries of softmax class probabilities (no-object
// dropped) times sigmoid masks (bilinearly resized to height x width); the per-pixel argmax as
// mpcat40 ids 1..40, [B, height, width] uint8.
torch::Tensor semantic_inference(const torch::Tensor& class_logits, const torch::Tensor& mask_logits, int height,
                                 int width);

}  // namespace segnav::models::seg
