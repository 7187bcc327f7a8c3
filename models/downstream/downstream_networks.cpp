#include "models/downstream/downstream_networks.h"

#include "models/core/checkpoint.h"
#include "models/sac/sac_evaluation.h"
#include "sims/core/check.h"
#include "sims/dataset/downstream_data.h"

namespace segnav::models::downstream {

namespace nn = torch::nn;

namespace {

nn::Sequential conv_gn_relu(int in, int out, int groups) {
  return nn::Sequential(nn::Conv2d(nn::Conv2dOptions(in, out, 3).padding(1).bias(false)), sac::group_norm(groups, out),
                        nn::Functional(torch::relu));
}

int frames_of(Task task) {
  switch (task) {
    case Task::kPose: return 2;
    case Task::kOpticalFlow:
    case Task::kSceneFlow: return 4;  // the paper: a clip of 4 RGB frames
    default: return 1;
  }
}

int out_channels_of(Task task) {
  switch (task) {
    case Task::kDepth: return 1;
    case Task::kNormal: return 3;
    case Task::kOpticalFlow: return 2;
    case Task::kSceneFlow: return 3;
    default: return 0;
  }
}

}  // namespace

torch::Tensor encoder_input(const torch::Tensor& frames) {
  SEGNAV_CHECK(frames.dim() == 4 && frames.size(3) == 3, "downstream: frames must be [N, H, W, 3]");
  return frames.permute({0, 3, 1, 2}).to(torch::kFloat).div(255.0).sub(0.5);
}

FpnDecoderImpl::FpnDecoderImpl(int c, int d, int groups, int out) : channels(d) {
  lateral = register_module("lateral", nn::ModuleList());
  for (int k = 0; k < 4; ++k) lateral->push_back(nn::Conv2d(nn::Conv2dOptions(c << k, d, 1)));
  smooth = register_module("smooth", conv_gn_relu(d, d, groups));
  up1 = register_module("up1", conv_gn_relu(d, d / 2 > 0 ? d / 2 : 1, groups));
  up2 = register_module("up2", nn::Conv2d(nn::Conv2dOptions(d / 2 > 0 ? d / 2 : 1, out, 3).padding(1)));
}

torch::Tensor FpnDecoderImpl::pyramid(const std::vector<torch::Tensor>& stages) {
  SEGNAV_ASSERT(stages.size() == 4);
  // Top-down: each coarser map upsampled (nearest, as in FPN) and added to the lateral of the next.
  torch::Tensor p = lateral[3]->as<nn::Conv2d>()->forward(stages[3]);
  for (int k = 2; k >= 0; --k) {
    const auto l = lateral[static_cast<std::size_t>(k)]->as<nn::Conv2d>()->forward(stages[static_cast<std::size_t>(k)]);
    p = l + torch::nn::functional::interpolate(
                p, torch::nn::functional::InterpolateFuncOptions().size(std::vector<std::int64_t>{l.size(2), l.size(3)}).mode(torch::kNearest));
  }
  return smooth->forward(p);
}

torch::Tensor FpnDecoderImpl::decode(const torch::Tensor& stride4, std::vector<std::int64_t> size) {
  namespace F = torch::nn::functional;
  auto bilinear = [](const torch::Tensor& x, std::vector<std::int64_t> s) {
    return F::interpolate(x, F::InterpolateFuncOptions().size(s).mode(torch::kBilinear).align_corners(false));
  };
  const std::vector<std::int64_t> half{(size[0] + 1) / 2, (size[1] + 1) / 2};
  const auto x = up1->forward(bilinear(stride4, half));
  return up2->forward(bilinear(x, size));
}

DownstreamNetImpl::DownstreamNetImpl(Task t, const sac::SacModelConfig& sizes, const DownstreamConfig& config)
    : task(t), early_fusion(is_flow_task(t) && config.flow_fusion == "early") {
  resnet = register_module("resnet", sac::ResNet9(sizes.base_channels, sizes.groups, early_fusion ? 3 * frames_of(task) : 3));
  const int c = sizes.base_channels, d = config.fpn_channels;
  if (task == Task::kPose) {
    // Siamese: both frames through the same ResNet; the classifier reads their pooled last stages
    // side by side (2 x 2 spatial cells each, so where things moved survives the pooling).
    const int in = 2 * 8 * c * 4;
    classifier = register_module(
        "classifier", nn::Sequential(nn::Linear(in, config.pose_hidden), nn::Functional(torch::relu),
                                     nn::Linear(config.pose_hidden, sim::dataset::kPoseClasses)));
    return;
  }
  fpn = register_module("fpn", FpnDecoder(c, d, sizes.groups, out_channels_of(task)));
  if (is_flow_task(task) && !early_fusion) {
    const std::int64_t k = config.temporal_spatial_kernel, pad = k / 2;
    auto conv3d = [&] { return nn::Conv3d(nn::Conv3dOptions(d, d, {3, k, k}).padding({1, pad, pad})); };
    temporal = register_module("temporal", nn::Sequential(conv3d(), nn::Functional(torch::relu), conv3d(),
                                                          nn::Functional(torch::relu)));
  }
}

std::vector<torch::Tensor> DownstreamNetImpl::head_parameters() {
  std::vector<torch::Tensor> out;
  for (const auto& item : named_parameters())
    if (item.key().rfind("resnet.", 0) != 0) out.push_back(item.value());
  return out;
}

torch::Tensor DownstreamNetImpl::forward(const torch::Tensor& frames) {
  SEGNAV_CHECK(frames.dim() == 5 && frames.size(4) == 3, "downstream: frames must be [B, F, H, W, 3]");
  SEGNAV_CHECK(frames.size(1) == frames_of(task), std::string("downstream ") + task_name(task) + ": expected " +
                                                      std::to_string(frames_of(task)) + " frames per sample, got " +
                                                      std::to_string(frames.size(1)));
  const auto b = frames.size(0), f = frames.size(1);
  const std::vector<std::int64_t> size{frames.size(2), frames.size(3)};
  if (early_fusion) {
    // [B, F * 3, H, W]: frame k's RGB in channels 3k..3k+2, the inflated stem's order.
    const auto stacked = encoder_input(frames.flatten(0, 1)).reshape({b, f * 3, size[0], size[1]});
    return torch::tanh(fpn->decode(fpn->pyramid(resnet->stages(stacked)), size));
  }
  const auto stages = resnet->stages(encoder_input(frames.flatten(0, 1)));
  if (task == Task::kPose) {
    const auto pooled = torch::adaptive_avg_pool2d(stages.back(), {2, 2});  // [B * 2, 8c, 2, 2]
    return classifier->forward(pooled.reshape({b, -1}));
  }
  auto p = fpn->pyramid(stages);  // [B * F, D, h, w]
  if (temporal) {
    // [B, D, F, h, w]: Conv3D over time, then the last frame's map (the flow from frame 4 to 5).
    auto clip = p.view({b, f, p.size(1), p.size(2), p.size(3)}).permute({0, 2, 1, 3, 4});
    p = temporal->forward(clip).select(2, f - 1);
  }
  const auto out = fpn->decode(p, size);
  switch (task) {
    case Task::kDepth: return torch::sigmoid(out);
    case Task::kNormal: return torch::nn::functional::normalize(out, torch::nn::functional::NormalizeFuncOptions().dim(1).eps(1e-6));
    default: return torch::tanh(out);
  }
}

sac::SacModelConfig encoder_sizes(const std::string& path) {
  // From the metadata alone: every SAC checkpoint (training, policy, encoder) records its model's
  // sizes under config.model.
  const auto meta = read_checkpoint_meta(path, "");
  SEGNAV_CHECK(meta.model == "sac" || meta.model == "sac-policy" || meta.model == "sac-encoder",
               path + ": a '" + meta.model + "' checkpoint, but a SAC one ('sac', 'sac-policy' or 'sac-encoder') is needed");
  sac::SacModelConfig sizes;
  try {
    sizes.base_channels = meta.config.at("model").at("base_channels").get<int>();
    sizes.groups = meta.config.at("model").at("groups").get<int>();
  } catch (const std::exception& e) {
    throw Error(path + ": the checkpoint's config has no model sizes (" + e.what() + ")");
  }
  return sizes;
}

void load_pretrained_resnet(const std::string& path, sac::ResNet9& resnet) {
  const auto meta = read_checkpoint_meta(path, "");
  sac::ResNet9 source = meta.model == "sac-encoder" ? sac::load_encoder(path)->resnet
                                                   : sac::load_sac_policy(path).policy->encoder->resnet;
  SEGNAV_CHECK(source->base_channels == resnet->base_channels,
               path + ": its encoder has " + std::to_string(source->base_channels) + " base channels, the network " +
                   std::to_string(resnet->base_channels));
  torch::NoGradGuard no_grad;
  const auto from = source->named_parameters(), to = resnet->named_parameters();
  SEGNAV_CHECK(from.size() == to.size(), path + ": its encoder's parameters do not match the network's");
  for (const auto& item : to) {
    const auto* src = from.find(item.key());
    SEGNAV_CHECK(src, path + ": encoder parameter " + item.key() + " does not match");
    const auto want = item.value().sizes();
    if (item.key() == "stem.weight" && src->dim() == 4 && want.size() == 4 && want[1] != src->size(1) &&
        want[1] % src->size(1) == 0 && want[0] == src->size(0) && want[2] == src->size(2) && want[3] == src->size(3)) {
      // Early fusion: the RGB filters inflated over the stacked frames, each divided by the frame
      // count (Carreira & Zisserman 2017). Weight standardisation makes them the standardised RGB
      // filters side by side, and the group norm after the stem scales a clip of one repeated frame
      // back to the encoder's response to that frame.
      const auto frames = want[1] / src->size(1);
      item.value().copy_(src->repeat({1, frames, 1, 1}) / static_cast<double>(frames));
      continue;
    }
    SEGNAV_CHECK(src->sizes() == want, path + ": encoder parameter " + item.key() + " does not match");
    item.value().copy_(*src);
  }
}

}  // namespace segnav::models::downstream
