// SAC PointGoal's networks (the embodiment paper, Sec. 3.2-3.3).
//
// SacEncoder: each RGB frame of the stack through a 9-layer ResNet with Weight Standardisation
// and GroupNorm (a stem convolution and four basic blocks of two convolutions), a 3-layer Conv1D
// over the stack's per-frame features, a 2-layer MLP over the stacked sensor vectors, and a
// 2-layer fusion MLP over both. Its output ends in LayerNorm + tanh (SAC-AE's encoder output,
// Yarats et al. 2019: it keeps the critic's features bounded). It is a module of its own with
// save/load: the downstream tasks reuse it.
//
// The actor is a tanh-Gaussian over (v, omega) in [-1, 1]^2; the critic is twin Q heads. As in
// SAC-AE and DrQ the critic's loss trains the encoder and the actor reads its features detached;
// the target critic keeps a target encoder of its own, both Polyak-averaged.
#pragma once

#include <torch/torch.h>

#include <string>

#include "models/sac/sac_config.h"

namespace segnav::models::sac {

// A convolution whose weights are standardised per output channel before use (Qiao et al. 2019):
// w_hat = (w - mean(w)) / sqrt(var(w) + eps), mean and var over the input channels and kernel.
struct WSConv2dImpl : torch::nn::Module {
  WSConv2dImpl(int in, int out, int kernel, int stride = 1, int padding = 0, bool bias = false);
  torch::Tensor standardized_weight() const;
  torch::Tensor forward(const torch::Tensor& x);
  torch::Tensor weight, bias;
  int stride, padding;
  static constexpr double kEps = 1e-5;
};
TORCH_MODULE(WSConv2d);

// conv-GN-ReLU-conv-GN plus the (projected) input, ReLU.
struct WsBlockImpl : torch::nn::Module {
  WsBlockImpl(int in, int out, int stride, int groups);
  torch::Tensor forward(const torch::Tensor& x);
  WSConv2d conv1{nullptr}, conv2{nullptr}, project{nullptr};
  torch::nn::GroupNorm norm1{nullptr}, norm2{nullptr}, project_norm{nullptr};
};
TORCH_MODULE(WsBlock);

// The 9-layer ResNet: [N, 3, H, W] float -> [N, 8c] (global average pool), and the feature maps
// of each stage for decoders (strides 4, 8, 16, 32: the stem convolves at stride 2 and max-pools).
// in_channels other than 3: frames stacked along the channels (the downstream flows' early fusion).
struct ResNet9Impl : torch::nn::Module {
  ResNet9Impl(int base_channels, int groups, int in_channels = 3);
  torch::Tensor forward(const torch::Tensor& x);
  std::vector<torch::Tensor> stages(const torch::Tensor& x);
  int out_channels() const { return 8 * base_channels; }
  int base_channels;
  WSConv2d stem{nullptr};
  torch::nn::GroupNorm stem_norm{nullptr};
  WsBlock block1{nullptr}, block2{nullptr}, block3{nullptr}, block4{nullptr};
};
TORCH_MODULE(ResNet9);

// GroupNorm with min(groups, channels) groups.
torch::nn::GroupNorm group_norm(int groups, int channels);

struct SacEncoderImpl : torch::nn::Module {
  SacEncoderImpl(const SacModelConfig& model, int sensor_size);
  // frames: [B, F, H, W, 3] uint8, sensors: [B, F * S] float -> [B, fusion_dim].
  torch::Tensor forward(const torch::Tensor& frames, const torch::Tensor& sensors);
  // Per-frame ResNet features of [B, W, H, W, 3] uint8 -> [B, W, 8c] (windows of any length).
  torch::Tensor frame_features(const torch::Tensor& frames);
  // The rest from per-frame features [B, F, 8c] and stacked sensors [B, F * S].
  torch::Tensor fuse(const torch::Tensor& features, const torch::Tensor& sensors);
  int out_dim() const { return model.fusion_dim; }
  SacModelConfig model;
  int sensor_size;
  ResNet9 resnet{nullptr};
  torch::nn::Sequential temporal{nullptr}, sensor_mlp{nullptr}, fusion{nullptr};
};
TORCH_MODULE(SacEncoder);

// Saves / loads the encoder alone with its sizes (a file the downstream tasks start from).
void save_encoder(SacEncoder& encoder, const std::string& path);
SacEncoder load_encoder(const std::string& path);

struct SacActorImpl : torch::nn::Module {
  SacActorImpl(int feature_dim, const SacModelConfig& model);
  // The Gaussian's mean and log std (bounded to the model's range by a tanh).
  std::pair<torch::Tensor, torch::Tensor> forward(const torch::Tensor& features);
  // A reparameterised sample squashed by tanh and its log-probability [B] (with the tanh
  // correction); deterministic: tanh(mean) with the log-probability of that point.
  std::pair<torch::Tensor, torch::Tensor> sample(const torch::Tensor& features, bool deterministic = false);
  torch::nn::Sequential trunk{nullptr};
  float log_std_min, log_std_max;
};
TORCH_MODULE(SacActor);

struct SacCriticImpl : torch::nn::Module {
  SacCriticImpl(int feature_dim, int action_dim, int hidden);
  std::pair<torch::Tensor, torch::Tensor> forward(const torch::Tensor& features, const torch::Tensor& actions);
  torch::nn::Sequential q1{nullptr}, q2{nullptr};
};
TORCH_MODULE(SacCritic);

inline constexpr int kActionDim = 2;  // (v, omega), each in [-1, 1] x the task's top speed

// Everything SAC trains: encoder + critic, their targets, the actor, the log temperature.
struct SacModelImpl : torch::nn::Module {
  SacModelImpl(const SacModelConfig& model, int sensor_size, float initial_alpha);
  SacEncoder encoder{nullptr}, target_encoder{nullptr};
  SacCritic critic{nullptr}, target_critic{nullptr};
  SacActor actor{nullptr};
  torch::Tensor log_alpha;
  // What rollout workers and evaluation agents run: the encoder and the actor, in this order.
  std::vector<torch::Tensor> acting_parameters();
};
TORCH_MODULE(SacModel);

// The policy a worker runs: an encoder and an actor, loaded from a flat parameter vector.
struct SacPolicyImpl : torch::nn::Module {
  SacPolicyImpl(const SacModelConfig& model, int sensor_size);
  // Actions [B, 2] in [-1, 1] for stacked observations.
  torch::Tensor act(const torch::Tensor& frames, const torch::Tensor& sensors, bool deterministic);
  std::vector<torch::Tensor> acting_parameters();
  SacEncoder encoder{nullptr};
  SacActor actor{nullptr};
};
TORCH_MODULE(SacPolicy);

// Flattens / restores a parameter list (the parameter message's payload).
torch::Tensor flatten_parameters(const std::vector<torch::Tensor>& parameters);
void unflatten_parameters(const torch::Tensor& flat, const std::vector<torch::Tensor>& parameters);
std::int64_t parameter_count(const std::vector<torch::Tensor>& parameters);

}  // namespace segnav::models::sac
