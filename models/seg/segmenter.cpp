#include "models/seg/segmenter.h"

#include <cmath>
#include <limits>
#include <numbers>

namespace segnav::models::seg {
namespace {

namespace nn = torch::nn;

nn::Conv2d conv(int in, int out, int kernel, int stride = 1, bool bias = false) {
  return nn::Conv2d(nn::Conv2dOptions(in, out, kernel).stride(stride).padding(kernel / 2).bias(bias));
}

// ResNet's basic (18/34) and bottleneck (50) residual blocks.
class ResidualBlockImpl : public nn::Module {
 public:
  ResidualBlockImpl(int in, int width, int stride, bool bottleneck) {
    const int out = bottleneck ? 4 * width : width;
    nn::Sequential body;
    if (bottleneck) {
      body->push_back(conv(in, width, 1));
      body->push_back(nn::BatchNorm2d(width));
      body->push_back(nn::ReLU());
      body->push_back(conv(width, width, 3, stride));
      body->push_back(nn::BatchNorm2d(width));
      body->push_back(nn::ReLU());
      body->push_back(conv(width, out, 1));
    } else {
      body->push_back(conv(in, width, 3, stride));
      body->push_back(nn::BatchNorm2d(width));
      body->push_back(nn::ReLU());
      body->push_back(conv(width, out, 3));
    }
    body->push_back(nn::BatchNorm2d(out));
    body_ = register_module("body", body);
    if (stride != 1 || in != out) {
      nn::Sequential shortcut;
      shortcut->push_back(conv(in, out, 1, stride));
      shortcut->push_back(nn::BatchNorm2d(out));
      shortcut_ = register_module("shortcut", shortcut);
    }
  }
  torch::Tensor forward(const torch::Tensor& x) {
    return torch::relu(body_->forward(x) + (shortcut_ ? shortcut_->forward(x) : x));
  }

 private:
  nn::Sequential body_{nullptr}, shortcut_{nullptr};
};
TORCH_MODULE(ResidualBlock);

nn::Sequential conv_norm_relu(int in, int out, int kernel) {
  nn::Sequential s;
  s->push_back(conv(in, out, kernel));
  s->push_back(nn::GroupNorm(8, out));
  s->push_back(nn::ReLU());
  return s;
}

// DETR / Mask2Former sine position encoding of an h x w map: dim/2 channels for y, dim/2 for x.
torch::Tensor sine_positions(int64_t h, int64_t w, int dim, const torch::TensorOptions& options) {
  const int half = dim / 2;
  constexpr double kTemperature = 10000;
  auto i = torch::arange(half, options);
  auto scale = torch::pow(kTemperature, 2 * torch::floor(i / 2) / half);
  auto encode = [&](int64_t n) {
    auto t = torch::arange(1, n + 1, options) / (static_cast<double>(n) + 1e-6) * (2 * std::numbers::pi);
    auto a = t.unsqueeze(1) / scale;  // [n, half]
    return torch::stack({a.slice(1, 0, half, 2).sin(), a.slice(1, 1, half, 2).cos()}, 2).flatten(1);
  };
  auto py = encode(h).unsqueeze(1).expand({h, w, half});
  auto px = encode(w).unsqueeze(0).expand({h, w, half});
  return torch::cat({py, px}, 2).permute({2, 0, 1});  // [dim, h, w]
}

}  // namespace

ResNetBackboneImpl::ResNetBackboneImpl(const SegmenterModelConfig& config) {
  const bool bottleneck = config.backbone_depth == 50;
  const std::vector<int> blocks = config.backbone_depth == 18 ? std::vector<int>{2, 2, 2, 2} : std::vector<int>{3, 4, 6, 3};
  const int w = config.backbone_width;
  stem_ = nn::Sequential();
  stem_->push_back(conv(3, w, 3, 2));
  stem_->push_back(nn::BatchNorm2d(w));
  stem_->push_back(nn::ReLU());
  if (config.stem_stride == 4) stem_->push_back(nn::MaxPool2d(nn::MaxPool2dOptions(3).stride(2).padding(1)));
  register_module("stem", stem_);
  int in = w;
  for (int s = 0; s < 4; ++s) {
    const int width = w << s;
    nn::Sequential stage;
    for (int b = 0; b < blocks[static_cast<std::size_t>(s)]; ++b) {
      stage->push_back(ResidualBlock(in, width, b == 0 && s > 0 ? 2 : 1, bottleneck));
      in = bottleneck ? 4 * width : width;
    }
    stages_.push_back(register_module("res" + std::to_string(s + 2), stage));
    channels_.push_back(in);
  }
}

std::vector<torch::Tensor> ResNetBackboneImpl::forward(const torch::Tensor& images) {
  std::vector<torch::Tensor> out;
  auto x = stem_->forward(images);
  for (auto& stage : stages_) {
    x = stage->forward(x);
    out.push_back(x);
  }
  return out;
}

PixelDecoderImpl::PixelDecoderImpl(const std::vector<int>& in_channels, const SegmenterModelConfig& config) {
  for (std::size_t k = 0; k < in_channels.size(); ++k) {
    nn::Sequential lateral;
    lateral->push_back(conv(in_channels[k], config.pixel_dim, 1));
    lateral->push_back(nn::GroupNorm(8, config.pixel_dim));
    lateral_.push_back(register_module("lateral" + std::to_string(k + 2), lateral));
    output_.push_back(register_module("output" + std::to_string(k + 2), conv_norm_relu(config.pixel_dim, config.pixel_dim, 3)));
  }
  mask_projection_ = register_module("mask_projection", nn::Conv2d(nn::Conv2dOptions(config.pixel_dim, config.mask_dim, 1)));
}

PixelDecoderOutput PixelDecoderImpl::forward(const std::vector<torch::Tensor>& features) {
  // Top-down: each level adds the coarser level, upsampled (FPN).
  std::vector<torch::Tensor> levels(features.size());
  torch::Tensor above;
  for (int k = static_cast<int>(features.size()) - 1; k >= 0; --k) {
    const auto i = static_cast<std::size_t>(k);
    auto x = lateral_[i]->forward(features[i]);
    if (above.defined())
      x = x + torch::nn::functional::interpolate(
                  above, torch::nn::functional::InterpolateFuncOptions()
                             .size(std::vector<int64_t>{x.size(2), x.size(3)})
                             .mode(torch::kNearest));
    above = output_[i]->forward(x);
    levels[i] = above;
  }
  PixelDecoderOutput out;
  out.mask_features = mask_projection_->forward(levels[0]);
  out.multi_scale = {levels[3], levels[2], levels[1]};
  return out;
}

AttentionImpl::AttentionImpl(int dim, int heads) : heads_(heads) {
  q_ = register_module("q", nn::Linear(dim, dim));
  k_ = register_module("k", nn::Linear(dim, dim));
  v_ = register_module("v", nn::Linear(dim, dim));
  out_ = register_module("out", nn::Linear(dim, dim));
}

torch::Tensor AttentionImpl::forward(const torch::Tensor& query, const torch::Tensor& key, const torch::Tensor& value,
                                     const torch::Tensor& blocked) {
  const int64_t L = query.size(0), S = key.size(0), B = query.size(1), D = query.size(2), h = heads_;
  // [L, B, D] -> [B * heads, L, D / heads]
  auto split = [&](const torch::Tensor& x, int64_t n) { return x.reshape({n, B * h, D / h}).transpose(0, 1); };
  auto q = split(q_->forward(query), L) / std::sqrt(static_cast<double>(D / h));
  auto k = split(k_->forward(key), S), v = split(v_->forward(value), S);
  auto scores = torch::bmm(q, k.transpose(1, 2));  // [B * heads, L, S]
  if (blocked.defined()) scores = scores.masked_fill(blocked, -std::numeric_limits<float>::infinity());
  auto mixed = torch::bmm(torch::softmax(scores, -1), v);  // [B * heads, L, D / heads]
  return out_->forward(mixed.transpose(0, 1).reshape({L, B, D}));
}

MaskedDecoderImpl::MaskedDecoderImpl(int in_channels, const SegmenterModelConfig& config) : config_(config) {
  const int d = config.hidden_dim;
  for (int l = 0; l < 3; ++l)
    input_projection_.push_back(register_module("input_projection" + std::to_string(l),
                                                nn::Conv2d(nn::Conv2dOptions(in_channels, d, 1))));
  level_embedding_ = register_module("level_embedding", nn::Embedding(3, d));
  query_features_ = register_module("query_features", nn::Embedding(config.queries, d));
  query_positions_ = register_module("query_positions", nn::Embedding(config.queries, d));
  for (int l = 0; l < config.decoder_layers; ++l) {
    const auto n = std::to_string(l);
    cross_attention_.push_back(register_module("cross_attention" + n, Attention(d, config.heads)));
    self_attention_.push_back(register_module("self_attention" + n, Attention(d, config.heads)));
    cross_norm_.push_back(register_module("cross_norm" + n, nn::LayerNorm(nn::LayerNormOptions({d}))));
    self_norm_.push_back(register_module("self_norm" + n, nn::LayerNorm(nn::LayerNormOptions({d}))));
    ffn_norm_.push_back(register_module("ffn_norm" + n, nn::LayerNorm(nn::LayerNormOptions({d}))));
    nn::Sequential ffn;
    ffn->push_back(nn::Linear(d, config.ffn_dim));
    ffn->push_back(nn::ReLU());
    ffn->push_back(nn::Linear(config.ffn_dim, d));
    ffn_.push_back(register_module("ffn" + n, ffn));
  }
  decoder_norm_ = register_module("decoder_norm", nn::LayerNorm(nn::LayerNormOptions({d})));
  class_head_ = register_module("class_head", nn::Linear(d, kSemanticClasses + 1));
  mask_head_ = nn::Sequential();  // Mask2Former: a 3-layer MLP to the mask embedding
  mask_head_->push_back(nn::Linear(d, d));
  mask_head_->push_back(nn::ReLU());
  mask_head_->push_back(nn::Linear(d, d));
  mask_head_->push_back(nn::ReLU());
  mask_head_->push_back(nn::Linear(d, config.mask_dim));
  register_module("mask_head", mask_head_);
}

MaskedDecoderImpl::Heads MaskedDecoderImpl::predict(const torch::Tensor& queries, const torch::Tensor& mask_features,
                                                    c10::IntArrayRef size) {
  Heads h;
  auto q = decoder_norm_->forward(queries).transpose(0, 1);  // [B, Q, D]
  h.class_logits = class_head_->forward(q);
  h.mask_logits = torch::einsum("bqc,bchw->bqhw", {mask_head_->forward(q), mask_features});
  auto resized = torch::nn::functional::interpolate(
      h.mask_logits, torch::nn::functional::InterpolateFuncOptions()
                         .size(std::vector<int64_t>(size.begin(), size.end()))
                         .mode(torch::kBilinear)
                         .align_corners(false));
  // True = may not attend. [B * heads, Q, h*w], the layout MultiheadAttention takes.
  auto blocked = (resized.sigmoid().flatten(2) < 0.5).detach();
  // A query whose mask is empty everywhere attends everywhere instead (Mask2Former).
  blocked = blocked & ~blocked.all(-1, true);
  h.attention_mask = blocked.unsqueeze(1).expand({-1, config_.heads, -1, -1}).flatten(0, 1);
  return h;
}

DecoderOutput MaskedDecoderImpl::forward(const PixelDecoderOutput& pixels, const torch::Tensor& query_offset,
                                         const torch::Tensor& query_features) {
  const auto B = pixels.mask_features.size(0);
  std::vector<torch::Tensor> memory, positions;
  std::vector<std::vector<int64_t>> sizes;
  for (int l = 0; l < 3; ++l) {
    const auto& f = pixels.multi_scale[static_cast<std::size_t>(l)];
    sizes.push_back({f.size(2), f.size(3)});
    auto x = input_projection_[static_cast<std::size_t>(l)]->forward(f).flatten(2);  // [B, D, hw]
    x = x + level_embedding_->weight[l].view({1, -1, 1});
    memory.push_back(x.permute({2, 0, 1}));  // [hw, B, D]
    auto pos = sine_positions(f.size(2), f.size(3), config_.hidden_dim, f.options()).flatten(1);  // [D, hw]
    positions.push_back(pos.t().unsqueeze(1).expand({-1, B, -1}));
  }
  auto query_pos = query_positions_->weight.unsqueeze(1).expand({-1, B, -1});  // [Q, B, D]
  auto output = query_features.defined() ? query_features.transpose(0, 1)
                                          : query_features_->weight.unsqueeze(1).expand({-1, B, -1}).contiguous();
  if (query_offset.defined()) output = output + query_offset.transpose(0, 1);

  DecoderOutput out;
  auto heads = predict(output, pixels.mask_features, sizes[0]);
  out.class_logits.push_back(heads.class_logits);
  out.mask_logits.push_back(heads.mask_logits);
  for (int l = 0; l < config_.decoder_layers; ++l) {
    const auto i = static_cast<std::size_t>(l);
    const auto level = static_cast<std::size_t>(l % 3);
    // Masked cross-attention, then self-attention, then the FFN, each post-norm (Mask2Former).
    auto attended = cross_attention_[i]->forward(output + query_pos, memory[level] + positions[level], memory[level],
                                                 heads.attention_mask);
    output = cross_norm_[i]->forward(output + attended);
    auto q = output + query_pos;
    output = self_norm_[i]->forward(output + self_attention_[i]->forward(q, q, output));
    output = ffn_norm_[i]->forward(output + ffn_[i]->forward(output));
    heads = predict(output, pixels.mask_features, sizes[static_cast<std::size_t>((l + 1) % 3)]);
    out.class_logits.push_back(heads.class_logits);
    out.mask_logits.push_back(heads.mask_logits);
  }
  out.queries = decoder_norm_->forward(output).transpose(0, 1);
  return out;
}

SegmenterNetImpl::SegmenterNetImpl(const SegmenterModelConfig& config) : config_(config) {
  config_.validate();
  backbone = register_module("backbone", ResNetBackbone(config_));
  pixel_decoder = register_module("pixel_decoder", PixelDecoder(backbone->channels(), config_));
  decoder = register_module("decoder", MaskedDecoder(config_.pixel_dim, config_));
}

SegmenterOutput SegmenterNetImpl::forward(const torch::Tensor& images) {
  SegmenterOutput out;
  out.backbone = backbone->forward(images);
  out.pixels = pixel_decoder->forward(out.backbone);
  out.decoder = decoder->forward(out.pixels);
  return out;
}

torch::Tensor normalise_rgb(const torch::Tensor& rgb_hwc) {
  // ImageNet statistics, the usual ResNet input normalisation.
  static const auto mean = torch::tensor({0.485f, 0.456f, 0.406f}).view({1, 3, 1, 1});
  static const auto std = torch::tensor({0.229f, 0.224f, 0.225f}).view({1, 3, 1, 1});
  auto x = rgb_hwc.permute({0, 3, 1, 2}).to(torch::kFloat) / 255.f;
  return (x - mean.to(x.device())) / std.to(x.device());
}

torch::Tensor semantic_inference(const torch::Tensor& class_logits, const torch::Tensor& mask_logits, int height,
                                 int width) {
  auto probs = torch::softmax(class_logits, -1).slice(-1, 0, kSemanticClasses);  // [B, Q, 40]
  auto masks = torch::nn::functional::interpolate(mask_logits, torch::nn::functional::InterpolateFuncOptions()
                                                                   .size(std::vector<int64_t>{height, width})
                                                                   .mode(torch::kBilinear)
                                                                   .align_corners(false))
                   .sigmoid();
  auto scores = torch::einsum("bqc,bqhw->bchw", {probs, masks});
  return (scores.argmax(1) + 1).to(torch::kUInt8);
}

}  // namespace segnav::models::seg
