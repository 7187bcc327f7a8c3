#include "models/sac/sac_networks.h"

#include <cmath>

#include "models/core/checkpoint.h"
#include "sims/core/check.h"

namespace segnav::models::sac {

namespace nn = torch::nn;

WSConv2dImpl::WSConv2dImpl(int in, int out, int kernel, int stride_, int padding_, bool with_bias)
    : stride(stride_), padding(padding_) {
  weight = register_parameter("weight", torch::empty({out, in, kernel, kernel}));
  nn::init::kaiming_normal_(weight, 0.0, torch::kFanOut, torch::kReLU);
  if (with_bias) bias = register_parameter("bias", torch::zeros({out}));
}

torch::Tensor WSConv2dImpl::standardized_weight() const {
  const auto flat = weight.flatten(1);
  const auto mean = flat.mean(1, true);
  const auto var = flat.var(1, /*unbiased=*/false, true);
  return ((flat - mean) / torch::sqrt(var + kEps)).view_as(weight);
}

torch::Tensor WSConv2dImpl::forward(const torch::Tensor& x) {
  return torch::conv2d(x, standardized_weight(), bias, stride, padding);
}

nn::GroupNorm group_norm(int groups, int channels) {
  int g = std::min(groups, channels);
  while (channels % g != 0) --g;
  return nn::GroupNorm(nn::GroupNormOptions(g, channels));
}

WsBlockImpl::WsBlockImpl(int in, int out, int stride, int groups) {
  conv1 = register_module("conv1", WSConv2d(in, out, 3, stride, 1));
  norm1 = register_module("norm1", group_norm(groups, out));
  conv2 = register_module("conv2", WSConv2d(out, out, 3, 1, 1));
  norm2 = register_module("norm2", group_norm(groups, out));
  if (in != out || stride != 1) {
    project = register_module("project", WSConv2d(in, out, 1, stride, 0));
    project_norm = register_module("project_norm", group_norm(groups, out));
  }
}

torch::Tensor WsBlockImpl::forward(const torch::Tensor& x) {
  auto y = torch::relu(norm1(conv1(x)));
  y = norm2(conv2(y));
  const auto shortcut = project ? project_norm(project(x)) : x;
  return torch::relu(y + shortcut);
}

ResNet9Impl::ResNet9Impl(int c, int groups, int in_channels) : base_channels(c) {
  stem = register_module("stem", WSConv2d(in_channels, c, 3, 2, 1));
  stem_norm = register_module("stem_norm", group_norm(groups, c));
  block1 = register_module("block1", WsBlock(c, c, 1, groups));
  block2 = register_module("block2", WsBlock(c, 2 * c, 2, groups));
  block3 = register_module("block3", WsBlock(2 * c, 4 * c, 2, groups));
  block4 = register_module("block4", WsBlock(4 * c, 8 * c, 2, groups));
}

std::vector<torch::Tensor> ResNet9Impl::stages(const torch::Tensor& x) {
  std::vector<torch::Tensor> out;
  // ResNet's stem: a stride-2 convolution, then a 3x3 stride-2 max pool (He et al. 2016).
  auto y = block1(torch::max_pool2d(torch::relu(stem_norm(stem(x))), 3, 2, 1));
  out.push_back(y);
  y = block2(y);
  out.push_back(y);
  y = block3(y);
  out.push_back(y);
  y = block4(y);
  out.push_back(y);
  return out;
}

torch::Tensor ResNet9Impl::forward(const torch::Tensor& x) { return stages(x).back().mean({2, 3}); }

SacEncoderImpl::SacEncoderImpl(const SacModelConfig& m, int sensors) : model(m), sensor_size(sensors) {
  resnet = register_module("resnet", ResNet9(m.base_channels, m.groups));
  const int c = resnet->out_channels(), t = m.temporal_channels;
  temporal = register_module(
      "temporal", nn::Sequential(nn::Conv1d(nn::Conv1dOptions(c, t, 3).padding(1)), nn::Functional(torch::relu),
                                 nn::Conv1d(nn::Conv1dOptions(t, t, 3).padding(1)), nn::Functional(torch::relu),
                                 nn::Conv1d(nn::Conv1dOptions(t, t, 3).padding(1)), nn::Functional(torch::relu)));
  const int sensor_in = m.frame_stack * sensors;
  sensor_mlp = register_module("sensor_mlp", nn::Sequential(nn::Linear(sensor_in, m.sensor_hidden), nn::Functional(torch::relu),
                                                            nn::Linear(m.sensor_hidden, m.sensor_hidden),
                                                            nn::Functional(torch::relu)));
  fusion = register_module("fusion", nn::Sequential(nn::Linear(t * m.frame_stack + m.sensor_hidden, m.fusion_dim),
                                                    nn::Functional(torch::relu), nn::Linear(m.fusion_dim, m.fusion_dim),
                                                    nn::LayerNorm(nn::LayerNormOptions({m.fusion_dim})),
                                                    nn::Functional(torch::tanh)));
}

torch::Tensor SacEncoderImpl::frame_features(const torch::Tensor& frames) {
  SEGNAV_CHECK(frames.dim() == 5 && frames.size(4) == 3, "SAC encoder: frames must be [B, F, H, W, 3]");
  const auto b = frames.size(0), f = frames.size(1);
  const auto x = frames.flatten(0, 1).permute({0, 3, 1, 2}).to(torch::kFloat).div(255.0).sub(0.5);
  return resnet(x).view({b, f, -1});
}

torch::Tensor SacEncoderImpl::fuse(const torch::Tensor& features, const torch::Tensor& sensors) {
  SEGNAV_CHECK(features.size(1) == model.frame_stack, "SAC encoder: expected a stack of " +
                                                          std::to_string(model.frame_stack) + " frames, got " +
                                                          std::to_string(features.size(1)));
  const auto rgb = temporal->forward(features.transpose(1, 2)).flatten(1);
  return fusion->forward(torch::cat({rgb, sensor_mlp->forward(sensors)}, 1));
}

torch::Tensor SacEncoderImpl::forward(const torch::Tensor& frames, const torch::Tensor& sensors) {
  return fuse(frame_features(frames), sensors);
}

void save_encoder(SacEncoder& encoder, const std::string& path) {
  CheckpointMeta meta;
  meta.model = "sac-encoder";
  meta.config = {{"model", {{"frame_stack", encoder->model.frame_stack},
                            {"base_channels", encoder->model.base_channels},
                            {"groups", encoder->model.groups},
                            {"temporal_channels", encoder->model.temporal_channels},
                            {"sensor_hidden", encoder->model.sensor_hidden},
                            {"fusion_dim", encoder->model.fusion_dim}}},
                 {"sensor_size", encoder->sensor_size}};
  save_checkpoint(path, meta, *encoder, nullptr);
}

SacEncoder load_encoder(const std::string& path) {
  const auto meta = read_checkpoint_meta(path, "sac-encoder");
  SacModelConfig m;
  const auto& j = meta.config.at("model");
  m.frame_stack = j.at("frame_stack");
  m.base_channels = j.at("base_channels");
  m.groups = j.at("groups");
  m.temporal_channels = j.at("temporal_channels");
  m.sensor_hidden = j.at("sensor_hidden");
  m.fusion_dim = j.at("fusion_dim");
  SacEncoder encoder(m, meta.config.at("sensor_size").get<int>());
  load_checkpoint(path, "sac-encoder", *encoder, nullptr);
  return encoder;
}

namespace {

nn::Sequential mlp(int in, int hidden, int out) {
  return nn::Sequential(nn::Linear(in, hidden), nn::Functional(torch::relu), nn::Linear(hidden, hidden),
                        nn::Functional(torch::relu), nn::Linear(hidden, out));
}

}  // namespace

SacActorImpl::SacActorImpl(int feature_dim, const SacModelConfig& m)
    : log_std_min(m.log_std_min), log_std_max(m.log_std_max) {
  trunk = register_module("trunk", mlp(feature_dim, m.head_hidden, 2 * kActionDim));
}

std::pair<torch::Tensor, torch::Tensor> SacActorImpl::forward(const torch::Tensor& features) {
  const auto out = trunk->forward(features);
  const auto mean = out.slice(1, 0, kActionDim);
  // SAC-AE's bound: tanh onto [min, max].
  const auto log_std = log_std_min + 0.5f * (log_std_max - log_std_min) * (torch::tanh(out.slice(1, kActionDim)) + 1);
  return {mean, log_std};
}

std::pair<torch::Tensor, torch::Tensor> SacActorImpl::sample(const torch::Tensor& features, bool deterministic) {
  const auto [mean, log_std] = forward(features);
  const auto std = log_std.exp();
  const auto noise = deterministic ? torch::zeros_like(mean) : torch::randn_like(mean);
  const auto u = mean + std * noise;
  const auto action = torch::tanh(u);
  // log N(u; mean, std) - sum log(1 - tanh(u)^2), the latter in the stable form
  // 2 (log 2 - u - softplus(-2u)).
  const auto gaussian = (-0.5 * noise.pow(2) - log_std - 0.5 * std::log(2 * M_PI)).sum(1);
  const auto correction = (2 * (std::log(2.0) - u - torch::softplus(-2 * u))).sum(1);
  return {action, gaussian - correction};
}

SacCriticImpl::SacCriticImpl(int feature_dim, int action_dim, int hidden) {
  q1 = register_module("q1", mlp(feature_dim + action_dim, hidden, 1));
  q2 = register_module("q2", mlp(feature_dim + action_dim, hidden, 1));
}

std::pair<torch::Tensor, torch::Tensor> SacCriticImpl::forward(const torch::Tensor& features, const torch::Tensor& actions) {
  const auto x = torch::cat({features, actions}, 1);
  return {q1->forward(x).squeeze(1), q2->forward(x).squeeze(1)};
}

SacModelImpl::SacModelImpl(const SacModelConfig& m, int sensor_size, float initial_alpha) {
  encoder = register_module("encoder", SacEncoder(m, sensor_size));
  target_encoder = register_module("target_encoder", SacEncoder(m, sensor_size));
  critic = register_module("critic", SacCritic(m.fusion_dim, kActionDim, m.head_hidden));
  target_critic = register_module("target_critic", SacCritic(m.fusion_dim, kActionDim, m.head_hidden));
  actor = register_module("actor", SacActor(m.fusion_dim, m));
  log_alpha = register_parameter("log_alpha", torch::full({1}, std::log(initial_alpha)));
  torch::NoGradGuard no_grad;
  auto copy = [](torch::nn::Module& to, torch::nn::Module& from) {
    auto t = to.parameters(), f = from.parameters();
    for (std::size_t i = 0; i < t.size(); ++i) t[i].copy_(f[i]);
    for (auto& p : t) p.set_requires_grad(false);
  };
  copy(*target_encoder, *encoder);
  copy(*target_critic, *critic);
}

namespace {

// The encoder's parameters, then the actor's: the parameter message's order on both sides.
std::vector<torch::Tensor> encoder_then_actor(SacEncoder& encoder, SacActor& actor) {
  auto p = encoder->parameters();
  for (const auto& a : actor->parameters()) p.push_back(a);
  return p;
}

}  // namespace

std::vector<torch::Tensor> SacModelImpl::acting_parameters() { return encoder_then_actor(encoder, actor); }

SacPolicyImpl::SacPolicyImpl(const SacModelConfig& m, int sensor_size) {
  encoder = register_module("encoder", SacEncoder(m, sensor_size));
  actor = register_module("actor", SacActor(m.fusion_dim, m));
}

torch::Tensor SacPolicyImpl::act(const torch::Tensor& frames, const torch::Tensor& sensors, bool deterministic) {
  torch::NoGradGuard no_grad;
  return actor->sample(encoder->forward(frames, sensors), deterministic).first;
}

std::vector<torch::Tensor> SacPolicyImpl::acting_parameters() { return encoder_then_actor(encoder, actor); }

torch::Tensor flatten_parameters(const std::vector<torch::Tensor>& parameters) {
  std::vector<torch::Tensor> flat;
  for (const auto& p : parameters) flat.push_back(p.detach().reshape({-1}).to(torch::kCPU, torch::kFloat));
  return torch::cat(flat);
}

void unflatten_parameters(const torch::Tensor& flat, const std::vector<torch::Tensor>& parameters) {
  SEGNAV_CHECK(flat.numel() == parameter_count(parameters), "parameter message holds " + std::to_string(flat.numel()) +
                                                                 " values, the model " +
                                                                 std::to_string(parameter_count(parameters)));
  torch::NoGradGuard no_grad;
  std::int64_t offset = 0;
  for (const auto& p : parameters) {
    p.copy_(flat.slice(0, offset, offset + p.numel()).view_as(p));
    offset += p.numel();
  }
}

std::int64_t parameter_count(const std::vector<torch::Tensor>& parameters) {
  std::int64_t n = 0;
  for (const auto& p : parameters) n += p.numel();
  return n;
}

}  // namespace segnav::models::sac
