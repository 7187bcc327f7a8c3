// SAC's update: the target and loss formulas against hand values, the Polyak update, DrQ's random
// shift, and the optimisers' state surviving a save and a load.
#include "models/sac/sac_update.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdlib>
#include <fstream>
#include <set>
#include <string>
#include <utility>

#include "sims/core/check.h"
#include "tests/unit/models/sac/sac_test_support.h"

namespace segnav::models::sac {
namespace {

using test::tiny_config;

TEST(Sac, SoftQTargetMatchesHandValues) {
  const auto y = soft_q_target(torch::tensor({1.0f, 0.5f}), torch::tensor({0.f, 1.f}), torch::tensor({2.f, 3.f}),
                               torch::tensor({1.5f, 4.f}), torch::tensor({-1.f, 0.5f}), 0.2, 0.99);
  // 1 + 0.99 (min(2, 1.5) - 0.2 x -1) = 2.683; a done transition keeps its reward only.
  EXPECT_NEAR(y[0].item<float>(), 2.683f, 1e-5);
  EXPECT_NEAR(y[1].item<float>(), 0.5f, 1e-6);
}

TEST(Sac, TemperatureLossAndItsGradientMatchHandValues) {
  auto log_alpha = torch::full({1}, std::log(0.5f)).requires_grad_(true);
  const auto loss = temperature_loss(log_alpha, torch::tensor({-1.f, -3.f}), -2.0);
  // -mean(log 0.5 x (-1 - 2), log 0.5 x (-3 - 2)) = 4 log 0.5
  EXPECT_NEAR(loss.item<float>(), 4 * std::log(0.5f), 1e-5);
  loss.backward();
  // d/d log alpha = -mean(log pi + target) = 4 > 0: entropy above target lowers alpha.
  EXPECT_NEAR(log_alpha.grad().item<float>(), 4.f, 1e-5);
}

TEST(Sac, ActorLossMatchesHandValues) {
  const auto loss = actor_loss(torch::tensor({1.f, 2.f}), torch::tensor({3.f, 0.f}), torch::tensor({-1.f, 1.f}), 0.1);
  // mean(0.1 x -1 - 1, 0.1 x 1 - 0) = (-1.1 + 0.1) / 2
  EXPECT_NEAR(loss.item<float>(), -0.5f, 1e-6);
}

TEST(Sac, PolyakUpdateMovesTargetsByTau) {
  torch::nn::Linear source(3, 2), target(3, 2);
  torch::NoGradGuard no_grad;
  for (auto& p : source->parameters()) p.fill_(1.f);
  for (auto& p : target->parameters()) p.fill_(0.f);
  polyak_update(*target, *source, 0.005);
  EXPECT_NEAR(target->weight[0][0].item<float>(), 0.005f, 1e-7);
  polyak_update(*target, *source, 0.005);
  EXPECT_NEAR(target->bias[1].item<float>(), 0.005f + 0.995f * 0.005f, 1e-7);
}

TEST(Sac, RandomShiftMovesEachWindowByOneClampedOffset) {
  torch::manual_seed(5);
  const int b = 64, t = 3, h = 16, w = 12, shift = 2;
  // Each pixel holds its own position, so the output says where it was read from.
  const auto position = (torch::arange(h).view({h, 1}) * w + torch::arange(w).view({1, w})).to(torch::kFloat);
  const auto frames = position.view({1, 1, h, w, 1}).expand({b, t, h, w, 2}).contiguous();
  EXPECT_TRUE(torch::equal(random_shift(frames, 0), frames));
  const auto out = random_shift(frames, shift);
  ASSERT_EQ(out.sizes(), frames.sizes());
  std::set<std::pair<int, int>> offsets;
  for (int k = 0; k < b; ++k) {
    const int centre = static_cast<int>(out[k][0][h / 2][w / 2][0].item<float>());
    const int dy = centre / w - h / 2, dx = centre % w - w / 2;
    ASSERT_LE(std::abs(dy), shift);
    ASSERT_LE(std::abs(dx), shift);
    offsets.insert({dy, dx});
    const auto rows = (torch::arange(h) + dy).clamp(0, h - 1), cols = (torch::arange(w) + dx).clamp(0, w - 1);
    const auto expected = (rows.view({h, 1}) * w + cols.view({1, w})).to(torch::kFloat);
    for (int f = 0; f < t; ++f)
      for (int c = 0; c < 2; ++c) ASSERT_TRUE(torch::equal(out[k][f].select(2, c), expected)) << k << " " << f;
  }
  EXPECT_GT(offsets.size(), 5u);  // 25 offsets are possible; one per window is drawn
}

// A random replay batch for `c`.
SacBatch random_batch(const SacConfig& c) {
  const int b = c.sac.batch_size, f = c.model.frame_stack;
  return {torch::randint(0, 255, {b, f + 1, c.task.camera.height, c.task.camera.width, 3}).to(torch::kUInt8),
          torch::randn({b, f + 1, c.sensor_size()}), torch::rand({b, 2}) * 2 - 1, torch::randn({b}), torch::zeros({b})};
}

TEST(SacUpdate, TheOptimisersStateSurvivesASaveAndALoad) {
  torch::manual_seed(0);
  const SacConfig c = tiny_config();
  SacLearner a(c, torch::kCPU);
  const auto batch = random_batch(c);
  for (int i = 0; i < 3; ++i) a.update(batch);
  const std::string file = ::testing::TempDir() + "/sac_optimizers.pt";
  a.save_optimizers(file);
  // The same parameters on three learners; b loads a's optimiser state, fresh does not.
  SacLearner b(c, torch::kCPU), fresh(c, torch::kCPU);
  for (SacLearner* l : {&b, &fresh}) {
    torch::NoGradGuard no_grad;
    const auto pa = a.model()->parameters(), pl = l->model()->parameters();
    for (std::size_t i = 0; i < pa.size(); ++i) pl[i].copy_(pa[i]);
    const auto ba = a.model()->buffers(), bl = l->model()->buffers();
    for (std::size_t i = 0; i < ba.size(); ++i) bl[i].copy_(ba[i]);
  }
  b.load_optimizers(file);
  const auto step = [&](SacLearner& l) {
    torch::manual_seed(1);
    return l.update(batch);
  };
  const auto sa = step(a), sb = step(b);
  step(fresh);
  EXPECT_DOUBLE_EQ(sa.critic_loss, sb.critic_loss);
  EXPECT_DOUBLE_EQ(sa.alpha, sb.alpha);
  const auto pa = a.model()->parameters(), pb = b.model()->parameters(), pf = fresh.model()->parameters();
  bool fresh_differs = false;
  for (std::size_t i = 0; i < pa.size(); ++i) {
    EXPECT_TRUE(torch::equal(pa[i], pb[i])) << i;
    fresh_differs |= !torch::equal(pa[i], pf[i]);
  }
  EXPECT_TRUE(fresh_differs) << "fresh optimisers step differently: the loaded state made the difference";
  std::ofstream(::testing::TempDir() + "/not_optimizers.pt") << "nothing";
  try {
    fresh.load_optimizers(::testing::TempDir() + "/not_optimizers.pt");
    FAIL() << "expected an error";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("not SAC's optimiser state"), std::string::npos) << e.what();
  }
}

}  // namespace
}  // namespace segnav::models::sac
