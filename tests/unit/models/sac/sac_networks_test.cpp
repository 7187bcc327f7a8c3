// SAC's networks: Weight Standardisation normalises each filter, and the tanh-Gaussian actor's
// log-probability matches the direct formula.
#include "models/sac/sac_networks.h"

#include <gtest/gtest.h>

#include <cmath>

namespace segnav::models::sac {
namespace {

TEST(Sac, WeightStandardisedConvNormalisesEachFilter) {
  torch::manual_seed(3);
  WSConv2d conv(3, 4, 3, 1, 1);
  {
    torch::NoGradGuard no_grad;
    conv->weight.mul_(7.f).add_(2.f);  // any scale and offset
  }
  const auto w = conv->standardized_weight().flatten(1);
  for (int o = 0; o < 4; ++o) {
    EXPECT_NEAR(w[o].mean().item<float>(), 0.f, 1e-5);
    EXPECT_NEAR(w[o].var(false).item<float>(), 1.f, 1e-3);
  }
  // The output is invariant to a filter's scale and offset, and equals a plain conv with w_hat.
  const auto x = torch::randn({2, 3, 8, 8});
  const auto y = conv->forward(x);
  {
    torch::NoGradGuard no_grad;
    conv->weight.mul_(0.25f).sub_(5.f);
  }
  EXPECT_TRUE(torch::allclose(conv->forward(x), y, 1e-4, 1e-4));
  EXPECT_TRUE(torch::allclose(torch::conv2d(x, conv->standardized_weight(), {}, 1, 1), y, 1e-4, 1e-4));
}

TEST(Sac, TanhGaussianLogProbabilityMatchesTheDirectFormula) {
  torch::manual_seed(5);
  SacModelConfig m;
  m.head_hidden = 8;
  SacActor actor(6, m);
  const auto f = torch::randn({5, 6});
  const auto [action, log_prob] = actor->sample(f, /*deterministic=*/true);
  const auto [mean, log_std] = actor->forward(f);
  // At u = mean: log N(mean; mean, std) - sum log(1 - tanh(mean)^2).
  const auto direct = (-log_std - 0.5 * std::log(2 * M_PI)).sum(1) - torch::log(1 - torch::tanh(mean).pow(2)).sum(1);
  EXPECT_TRUE(torch::allclose(log_prob, direct, 1e-4, 1e-4));
  EXPECT_TRUE(torch::allclose(action, torch::tanh(mean)));
  EXPECT_TRUE((log_std >= m.log_std_min).all().item<bool>() && (log_std <= m.log_std_max).all().item<bool>());
}

}  // namespace
}  // namespace segnav::models::sac
