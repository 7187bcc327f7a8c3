// Small convolutional building blocks shared by the policies' encoders. No normalisation layers:
// GroupNorm's backward dominates a CPU update at these sizes, and the encoders are shallow enough
// to train without it.
#pragma once

#include <torch/torch.h>

namespace segnav::models::core {

struct ResBlockImpl : torch::nn::Module {
  explicit ResBlockImpl(int c)
      : conv1(register_module("conv1", torch::nn::Conv2d(torch::nn::Conv2dOptions(c, c, 3).padding(1)))),
        conv2(register_module("conv2", torch::nn::Conv2d(torch::nn::Conv2dOptions(c, c, 3).padding(1)))) {}
  torch::Tensor forward(torch::Tensor x) { return torch::relu(x + conv2(torch::relu(conv1(x)))); }
  torch::nn::Conv2d conv1, conv2;
};
TORCH_MODULE(ResBlock);

// A stride-2 convolution from `in` to `out` channels, ReLU, one residual block.
inline void add_down_stage(torch::nn::Sequential& seq, int in, int out) {
  seq->push_back(torch::nn::Conv2d(torch::nn::Conv2dOptions(in, out, 3).stride(2).padding(1)));
  seq->push_back(torch::nn::Functional(torch::relu));
  seq->push_back(ResBlock(out));
}

}  // namespace segnav::models::core
