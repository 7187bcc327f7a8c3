// The downstream networks of the embodiment paper (Sec. 3.5, Fig. 3): the SAC encoder's ResNet as
// the bottom-up pathway of a Feature Pyramid Network (Lin et al. 2017) whose top-down pathway
// returns to full resolution for depth and surface normals; the same FPN per frame of a clip with
// Conv3D layers of kernel 3 x 1 x 1 over time for optical and scene flow (or, with early fusion,
// one FPN over the clip's frames stacked along the channels); a siamese encoder with an MLP
// classifier for the relative camera pose.
#pragma once

#include <torch/torch.h>

#include "models/downstream/downstream_config.h"
#include "models/sac/sac_networks.h"

namespace segnav::models::downstream {

// [N, H, W, 3] uint8 -> [N, 3, H, W] float, as the SAC encoder sees its frames (x / 255 - 0.5).
torch::Tensor encoder_input(const torch::Tensor& frames);

// Lateral 1x1 convolutions on the four ResNet stages (strides 4..32), the top-down sum, and two
// upsampling steps (x2 and x2, each a 3x3 convolution) back to the input's size.
struct FpnDecoderImpl : torch::nn::Module {
  FpnDecoderImpl(int base_channels, int channels, int groups, int out_channels);
  // The stride-4 map of the top-down pathway [N, C, H/4, W/4].
  torch::Tensor pyramid(const std::vector<torch::Tensor>& stages);
  // From a stride-4 map to [N, out, H, W] at `size` (no final activation).
  torch::Tensor decode(const torch::Tensor& stride4, std::vector<std::int64_t> size);
  torch::nn::ModuleList lateral{nullptr};
  torch::nn::Sequential smooth{nullptr}, up1{nullptr};
  torch::nn::Conv2d up2{nullptr};
  int channels;
};
TORCH_MODULE(FpnDecoder);

// One network per task: the ResNet (shared layout for every task) and the task's head.
struct DownstreamNetImpl : torch::nn::Module {
  DownstreamNetImpl(Task task, const sac::SacModelConfig& encoder_sizes, const DownstreamConfig& config);
  // frames [B, F, H, W, 3] uint8 (F: 2 for pose, 1 for depth and normals, 4 for the flows) ->
  // pose: logits [B, 64]; depth: [B, 1, H, W] in (0, 1); normal: unit [B, 3, H, W];
  // optical flow: [B, 2, H, W] and scene flow: [B, 3, H, W], both in (-1, 1).
  torch::Tensor forward(const torch::Tensor& frames);
  // The encoder's parameters (what "pretrained" initialises and freeze_encoder keeps fixed).
  std::vector<torch::Tensor> encoder_parameters() { return resnet->parameters(); }
  std::vector<torch::Tensor> head_parameters();

  Task task;
  bool early_fusion;  // flows with flow_fusion "early": one ResNet pass over the stacked clip
  sac::ResNet9 resnet{nullptr};
  FpnDecoder fpn{nullptr};
  torch::nn::Sequential temporal{nullptr};    // flows: Conv3D 3x1x1 over the clip
  torch::nn::Sequential classifier{nullptr};  // pose
};
TORCH_MODULE(DownstreamNet);

// The SAC checkpoint's encoder sizes, and its ResNet's weights copied into `resnet` (training
// checkpoint, exported policy or exported encoder). Errors name the file. A stem with k times the
// RGB channels (early fusion) gets the RGB filters inflated over the k frames.
sac::SacModelConfig encoder_sizes(const std::string& sac_checkpoint);
void load_pretrained_resnet(const std::string& sac_checkpoint, sac::ResNet9& resnet);

}  // namespace segnav::models::downstream
