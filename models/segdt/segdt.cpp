#include "models/segdt/segdt.h"

#include <cmath>
#include <limits>

#include "models/core/conv_blocks.h"
#include "models/policy/goalreacher.h"
#include "sims/core/check.h"
#include "sims/nav/actions.h"

namespace segnav::models::segdt {
namespace {

namespace nn = torch::nn;

// ResNet-18-style encoder of a one-channel map: four stride-2 residual stages (w, 2w, 4w, 4w
// channels), global average pooling -> [N, 4w].
nn::Sequential small_resnet(int width) {
  nn::Sequential s;
  core::add_down_stage(s, 1, width);
  core::add_down_stage(s, width, 2 * width);
  core::add_down_stage(s, 2 * width, 4 * width);
  core::add_down_stage(s, 4 * width, 4 * width);
  s->push_back(nn::AdaptiveAvgPool2d(nn::AdaptiveAvgPool2dOptions(1)));
  s->push_back(nn::Flatten());
  return s;
}

void copy_module(nn::Module& from, nn::Module& to) {
  torch::NoGradGuard no_grad;
  auto params = to.named_parameters(), buffers = to.named_buffers();
  for (const auto& p : from.named_parameters()) {
    auto* target = params.find(p.key());
    SEGNAV_CHECK(target && target->sizes() == p.value().sizes(),
                 "the segmenter's parameter " + p.key() + " does not fit SegDT's segmentation modules");
    target->copy_(p.value());
  }
  for (const auto& b : from.named_buffers()) {
    auto* target = buffers.find(b.key());
    SEGNAV_CHECK(target && target->sizes() == b.value().sizes(),
                 "the segmenter's buffer " + b.key() + " does not fit SegDT's segmentation modules");
    target->copy_(b.value());
  }
}

}  // namespace

void KVCache::clear() {
  keys.clear();
  values.clear();
  position = step = is_mask = torch::Tensor();
}

void KVCache::drop_before(int64_t first_step) {
  if (length() == 0) return;
  auto keep = step.ge(first_step).nonzero().squeeze(1);
  if (keep.size(0) == length()) return;
  for (auto& k : keys) k = k.index_select(2, keep.to(k.device()));
  for (auto& v : values) v = v.index_select(2, keep.to(v.device()));
  position = position.index_select(0, keep);
  step = step.index_select(0, keep);
  is_mask = is_mask.index_select(0, keep);
}

SegDTNetImpl::SegDTNetImpl(const SegDTModelConfig& config) : config_(config) {
  config_.validate();
  const auto& sc = config_.segmenter;
  // Checked here rather than in validate(): a training config's segmenter section is filled from
  // the segmenter's checkpoint when training starts.
  SEGNAV_CHECK(config_.query_path != "decoder_input" || config_.queries == sc.queries,
               "model.queries (" + std::to_string(config_.queries) + ") must equal the segmenter's decoder queries (" +
                   std::to_string(sc.queries) + ") when the query tokens are the decoder's input queries");
  const int d = config_.d_model;
  backbone = register_module("backbone", seg::ResNetBackbone(sc));
  pixel_decoder = register_module("pixel_decoder", seg::PixelDecoder(backbone->channels(), sc));
  decoder = register_module("decoder", seg::MaskedDecoder(sc.pixel_dim, sc));
  for (auto& p : backbone->parameters()) p.set_requires_grad(false);
  for (auto& p : pixel_decoder->parameters()) p.set_requires_grad(false);

  image_projection_ = register_module("image_projection", nn::Linear(sc.pixel_dim, d));
  queries_ = register_module("queries", nn::Embedding(config_.queries, d));
  query_projection_ = register_module("query_projection", nn::Linear(d, sc.hidden_dim));
  // Zero: at initialisation the decoder's queries are the segmenter's own, so SegDT starts as the
  // single-frame segmenter and learns what the history adds.
  if (config_.query_path == "offset")
    query_mix_ = register_parameter("query_mix", torch::zeros({sc.queries, config_.queries}));
  depth_encoder_ = register_module("depth_encoder", small_resnet(config_.depth_channels));
  depth_fc_ = register_module("depth_fc", nn::Linear(4 * config_.depth_channels, d));
  mask_encoder_ = register_module("mask_encoder", small_resnet(config_.mask_channels));
  mask_fc_ = register_module("mask_fc", nn::Linear(4 * config_.mask_channels + (config_.mask_statistics ? policy::kMaskFeatures : 0), d));
  category_ = register_module("category", nn::Embedding(policy::kCategoryVocabulary, d));
  action_ = register_module("previous_action", nn::Embedding(sim::nav::kActionCount + 1, d));
  timestep_ = register_module("timestep", nn::Embedding(config_.max_timestep, d));
  slot_ = register_module("slot", nn::Embedding(config_.slots_per_step(), d));
  for (int l = 0; l < config_.layers; ++l) {
    const auto n = std::to_string(l);
    attention_norm_.push_back(register_module("attention_norm" + n, nn::LayerNorm(nn::LayerNormOptions({d}))));
    qkv_.push_back(register_module("qkv" + n, nn::Linear(d, 3 * d)));
    attention_out_.push_back(register_module("attention_out" + n, nn::Linear(d, d)));
    ffn_norm_.push_back(register_module("ffn_norm" + n, nn::LayerNorm(nn::LayerNormOptions({d}))));
    nn::Sequential ffn;
    ffn->push_back(nn::Linear(d, config_.ffn_dim));
    ffn->push_back(nn::GELU());
    ffn->push_back(nn::Linear(config_.ffn_dim, d));
    ffn_.push_back(register_module("ffn" + n, ffn));
  }
  final_norm_ = register_module("final_norm", nn::LayerNorm(nn::LayerNormOptions({d})));
  auto mlp = [&](int out) {
    nn::Sequential s;
    s->push_back(nn::Linear(d, config_.head_hidden));
    s->push_back(nn::ReLU());
    s->push_back(nn::Linear(config_.head_hidden, out));
    return s;
  };
  actor_ = register_module("actor", mlp(config_.num_actions));
  critic_ = register_module("critic", mlp(1));
  torch::NoGradGuard no_grad;
  // GPT-2's initialisation of embeddings (std 0.02): unit-variance embeddings would drown the
  // projected image and depth features in every token.
  for (auto* e : {&category_, &action_, &timestep_, &slot_, &queries_}) (*e)->weight.normal_(0, 0.02);
  auto last = actor_->ptr<nn::LinearImpl>(2);
  last->weight.mul_(0.01);  // near-uniform initial action distribution
  last->bias.zero_();
}

void SegDTNetImpl::train(bool on) {
  nn::Module::train(on);
  backbone->eval();
  pixel_decoder->eval();
}

seg::PixelDecoderOutput SegDTNetImpl::frame_features(const torch::Tensor& images) {
  torch::NoGradGuard no_grad;
  return pixel_decoder->forward(backbone->forward(images));
}

torch::Tensor SegDTNetImpl::observation_tokens(const seg::PixelDecoderOutput& pixels, const FrameInputs& in) {
  const int G = config_.image_side(), S1 = config_.slots_per_step() - 1;
  const auto N = in.category.size(0);
  auto coarse = pixels.multi_scale.front();
  if (config_.image_grid > 0) {
    coarse = torch::adaptive_avg_pool2d(coarse, {G, G});
  } else {
    SEGNAV_CHECK(coarse.size(2) == G && coarse.size(3) == G,
                 "the coarsest pixel-decoder map is " + std::to_string(coarse.size(2)) + "x" +
                     std::to_string(coarse.size(3)) + ", not the " + std::to_string(G) + "x" + std::to_string(G) +
                     " the image tokens were sized for");
  }
  auto image = image_projection_->forward(coarse.flatten(2).transpose(1, 2));       // [N, G*G, d]
  auto action = action_->forward(in.previous_action).unsqueeze(1);                 // [N, 1, d]
  auto depth = depth_fc_->forward(depth_encoder_->forward((in.depth / config_.max_depth).clamp(0, 1))).unsqueeze(1);
  auto category = category_->forward(in.category.clamp(0, policy::kCategoryVocabulary - 1)).unsqueeze(1);
  auto queries = queries_->weight.unsqueeze(0).expand({N, -1, -1});
  auto tokens = torch::cat({action, image, depth, category, queries}, 1);          // [N, S-1, d]
  auto time = timestep_->forward(in.timestep.clamp(0, config_.max_timestep - 1)).unsqueeze(1);
  return tokens + slot_->weight.slice(0, 0, S1).unsqueeze(0) + time;
}

torch::Tensor SegDTNetImpl::mask_tokens(const torch::Tensor& masks, const FrameInputs& in) {
  auto features = mask_encoder_->forward(masks.unsqueeze(1));
  if (config_.mask_statistics) {
    const auto depth_m = in.depth.squeeze(1).clamp(0, config_.max_depth);
    features = torch::cat({features, policy::goal_mask_statistics(masks, depth_m, config_.max_depth)}, 1);
  }
  auto time = timestep_->forward(in.timestep.clamp(0, config_.max_timestep - 1));
  return mask_fc_->forward(features) + slot_->weight[config_.slots_per_step() - 1].unsqueeze(0) + time;
}

SegDTNetImpl::TokenLayout SegDTNetImpl::layout(int64_t first_step, int64_t T, bool mask_tokens) const {
  const int64_t S = config_.slots_per_step();
  const auto opts = torch::TensorOptions().dtype(torch::kLong);
  auto steps = torch::arange(first_step, first_step + T, opts);
  TokenLayout out;
  if (mask_tokens) {
    out.step = steps;
    out.position = steps * S + (S - 1);
  } else {
    auto slots = torch::arange(S - 1, opts);
    out.step = steps.unsqueeze(1).expand({T, S - 1}).reshape({-1});
    out.position = (steps.unsqueeze(1) * S + slots.unsqueeze(0)).reshape({-1});
  }
  out.is_mask = torch::full({out.step.size(0)}, mask_tokens, torch::TensorOptions().dtype(torch::kBool));
  return out;
}

torch::Tensor SegDTNetImpl::transformer(const torch::Tensor& input, const torch::Tensor& position,
                                        const torch::Tensor& step, const torch::Tensor& is_mask, KVCache& cache) {
  const int64_t B = input.size(0), n = input.size(1), d = config_.d_model, h = config_.heads, dh = d / h;
  const bool cached = cache.length() > 0;
  auto all_position = cached ? torch::cat({cache.position, position}) : position;
  auto all_mask = cached ? torch::cat({cache.is_mask, is_mask}) : is_mask;
  // True = may not attend: later tokens, and goal-mask tokens for any token that is not one.
  auto blocked = all_position.unsqueeze(0).gt(position.unsqueeze(1)) |
                 (all_mask.unsqueeze(0) & is_mask.logical_not().unsqueeze(1));
  blocked = blocked.to(input.device());
  if (cache.keys.empty()) {
    cache.keys.resize(static_cast<std::size_t>(config_.layers));
    cache.values.resize(static_cast<std::size_t>(config_.layers));
  }
  const double scale = 1.0 / std::sqrt(static_cast<double>(dh));
  auto x = input;
  for (std::size_t l = 0; l < static_cast<std::size_t>(config_.layers); ++l) {
    auto qkv = qkv_[l]->forward(attention_norm_[l]->forward(x)).view({B, n, 3, h, dh}).permute({2, 0, 3, 1, 4});
    auto q = qkv[0], k = qkv[1], v = qkv[2];  // [B, h, n, dh]
    if (cached) {
      k = torch::cat({cache.keys[l], k}, 2);
      v = torch::cat({cache.values[l], v}, 2);
    }
    cache.keys[l] = k;
    cache.values[l] = v;
    // One sequence at a time: a batch's [B, h, n, L] scores of long sequences pass the allocator's
    // mmap threshold (32 MB), and each would be fresh pages faulted in; one sequence's are reused.
    // In place: neither the scaling nor the masking needs its input kept for the backward pass.
    std::vector<torch::Tensor> mixed_parts;
    for (int64_t b = 0; b < B; ++b) {
      auto scores = torch::matmul(q[b], k[b].transpose(-2, -1));  // [h, n, L]
      scores.mul_(scale).masked_fill_(blocked, -std::numeric_limits<float>::infinity());
      mixed_parts.push_back(torch::matmul(torch::softmax(scores, -1), v[b]));
    }
    auto mixed = torch::stack(mixed_parts).transpose(1, 2).reshape({B, n, d});
    x = x + attention_out_[l]->forward(mixed);
    x = x + ffn_[l]->forward(ffn_norm_[l]->forward(x));
  }
  cache.position = all_position;
  cache.step = cached ? torch::cat({cache.step, step}) : step;
  cache.is_mask = all_mask;
  return final_norm_->forward(x);
}

seg::DecoderOutput SegDTNetImpl::segment(const torch::Tensor& query_tokens, const seg::PixelDecoderOutput& pixels) {
  auto projected = query_projection_->forward(query_tokens);  // [N, Q, hidden]
  if (config_.query_path == "decoder_input") return decoder->forward(pixels, {}, projected);
  return decoder->forward(pixels, torch::einsum("kq,nqh->nkh", {query_mix_, projected}));
}

torch::Tensor SegDTNetImpl::goal_masks_of(const seg::DecoderOutput& out, const torch::Tensor& category, int resolution) {
  auto semantic = seg::semantic_inference(out.class_logits.back(), out.mask_logits.back(), resolution, resolution);
  return semantic.to(torch::kLong).eq(category.view({-1, 1, 1})).to(torch::kFloat);
}

std::pair<torch::Tensor, torch::Tensor> SegDTNetImpl::heads(const torch::Tensor& h) {
  return {actor_->forward(h), critic_->forward(h).squeeze(-1)};
}

SequenceOutput SegDTNetImpl::forward_sequence(const FrameInputs& in, int B, int T, const torch::Tensor& ground_truth_masks,
                                              const torch::Tensor& use_ground_truth) {
  const int S1 = config_.slots_per_step() - 1, Q = config_.queries, d = config_.d_model;
  const int R = config_.segmenter.resolution;
  SEGNAV_ASSERT(in.category.size(0) == static_cast<int64_t>(B) * T);
  SequenceOutput out;
  out.pixels = frame_features(in.images);
  KVCache cache;
  const auto first = layout(0, T, false);
  auto pass1 = transformer(observation_tokens(out.pixels, in).view({B, T * S1, d}), first.position, first.step,
                           first.is_mask, cache);
  out.query_tokens = pass1.view({B, T, S1, d}).slice(2, config_.query_slot(), config_.query_slot() + Q).reshape({B * T, Q, d});
  const bool all_truth = ground_truth_masks.defined() && (!use_ground_truth.defined() || use_ground_truth.all().item<bool>());
  if (all_truth) {
    out.goal_masks = ground_truth_masks;
  } else {
    torch::NoGradGuard no_grad;
    auto predicted = goal_masks_of(segment(out.query_tokens.detach(), out.pixels), in.category, R);
    out.goal_masks = predicted;
    if (ground_truth_masks.defined()) {
      auto pick = use_ground_truth.to(torch::kBool).repeat_interleave(T).view({-1, 1, 1}).to(predicted.device());
      out.goal_masks = torch::where(pick, ground_truth_masks, predicted);
    }
  }
  const auto second = layout(0, T, true);
  auto pass2 = transformer(mask_tokens(out.goal_masks, in).view({B, T, d}), second.position, second.step,
                           second.is_mask, cache);
  std::tie(out.logits, out.value) = heads(pass2);
  return out;
}

StepOutput SegDTNetImpl::step(const seg::PixelDecoderOutput& pixels, const FrameInputs& in, KVCache& cache,
                               const torch::Tensor& ground_truth_mask) {
  const int S1 = config_.slots_per_step() - 1, Q = config_.queries, d = config_.d_model;
  const int64_t t = in.timestep[0].item<int64_t>();
  cache.drop_before(t - config_.context_steps + 1);
  const auto first = layout(t, 1, false);
  auto pass1 = transformer(observation_tokens(pixels, in).view({1, S1, d}), first.position, first.step, first.is_mask, cache);
  StepOutput out;
  if (ground_truth_mask.defined()) {
    out.goal_mask = ground_truth_mask;
  } else {
    auto queries = pass1.slice(1, config_.query_slot(), config_.query_slot() + Q);
    const auto decoded = segment(queries, pixels);
    const int R = config_.segmenter.resolution;
    out.semantic = seg::semantic_inference(decoded.class_logits.back(), decoded.mask_logits.back(), R, R);
    out.goal_mask = out.semantic.to(torch::kLong).eq(in.category.view({-1, 1, 1})).to(torch::kFloat);
    out.semantic = out.semantic[0];
  }
  const auto second = layout(t, 1, true);
  auto pass2 = transformer(mask_tokens(out.goal_mask, in).view({1, 1, d}), second.position, second.step,
                           second.is_mask, cache);
  auto [logits, value] = heads(pass2.view({1, d}));
  out.logits = logits[0];
  out.value = value[0];
  out.goal_mask = out.goal_mask[0];
  return out;
}

torch::Tensor soft_cross_entropy(const torch::Tensor& logits, const torch::Tensor& probs, const torch::Tensor& valid) {
  const auto w = valid.to(torch::kFloat);
  return (-(probs * torch::log_softmax(logits, -1)).sum(-1) * w).sum() / w.sum().clamp_min(1);
}

torch::Tensor masked_mse(const torch::Tensor& predicted, const torch::Tensor& target, const torch::Tensor& valid) {
  const auto w = valid.to(torch::kFloat);
  return ((predicted - target).pow(2) * w).sum() / w.sum().clamp_min(1);
}

void load_segmenter_modules(SegDTNetImpl& net, seg::SegmenterNetImpl& segmenter) {
  copy_module(*segmenter.backbone, *net.backbone);
  copy_module(*segmenter.pixel_decoder, *net.pixel_decoder);
  copy_module(*segmenter.decoder, *net.decoder);
}

}  // namespace segnav::models::segdt
