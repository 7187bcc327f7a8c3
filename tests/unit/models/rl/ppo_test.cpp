#include "models/rl/ppo.h"

#include <gtest/gtest.h>

#include "sims/core/check.h"
#include "test_policy.h"

namespace segnav::models::rl {
namespace {

using testing::random_rollout;
using testing::snapshot;
using testing::tiny_model;

TEST(Gae, MatchesHandComputedAdvantagesAndReturnsWithDoneMasks) {
  // T = 3, one environment; the episode ends with action 1, so step 1 bootstraps nothing and
  // step 0's advantage does not see step 2. γ 0.9, τ 0.8.
  auto rewards = torch::tensor({1.f, 0.f, 2.f}).view({3, 1});
  auto values = torch::tensor({0.5f, 0.4f, 0.3f}).view({3, 1});
  auto dones = torch::tensor({0.f, 1.f, 0.f}).view({3, 1});
  auto gae = compute_gae(rewards, values, dones, torch::tensor({0.2f}), 0.9f, 0.8f);
  // δ2 = 2 + 0.9·0.2 − 0.3 = 1.88; δ1 = 0 − 0.4 (done); δ0 = 1 + 0.9·0.4 − 0.5 = 0.86;
  // A0 = 0.86 + 0.9·0.8·(−0.4) = 0.572.
  const std::vector<float> adv{0.572f, -0.4f, 1.88f}, ret{1.072f, 0.f, 2.18f};
  for (int t = 0; t < 3; ++t) {
    EXPECT_NEAR(gae.advantages[t][0].item<float>(), adv[static_cast<std::size_t>(t)], 1e-5);
    EXPECT_NEAR(gae.returns[t][0].item<float>(), ret[static_cast<std::size_t>(t)], 1e-5);
  }
}

TEST(Gae, EnvironmentsAreIndependentAndTauOneIsMonteCarlo) {
  auto rewards = torch::tensor({1.f, 2.f, 3.f, 4.f}).view({2, 2});
  auto values = torch::zeros({2, 2});
  auto dones = torch::tensor({0.f, 0.f, 0.f, 1.f}).view({2, 2});
  auto gae = compute_gae(rewards, values, dones, torch::tensor({10.f, 10.f}), 0.5f, 1.0f);
  // env 0: returns 1 + 0.5·3 + 0.25·10 = 5, 3 + 0.5·10 = 8; env 1 ends at t = 1: 2 + 0.5·4 = 4, 4.
  EXPECT_NEAR(gae.returns[0][0].item<float>(), 5.f, 1e-5);
  EXPECT_NEAR(gae.returns[1][0].item<float>(), 8.f, 1e-5);
  EXPECT_NEAR(gae.returns[0][1].item<float>(), 4.f, 1e-5);
  EXPECT_NEAR(gae.returns[1][1].item<float>(), 4.f, 1e-5);
}

// One sample whose probability ratio against the old policy is 1.5, with advantage `adv`.
PpoLoss ratio_one_and_a_half(float adv, torch::Tensor& logits) {
  logits = torch::tensor({0.3f, -0.2f, 0.1f, 0.5f}).view({1, 4}).requires_grad_(true);
  auto old = (torch::log_softmax(logits, 1)[0][1] - std::log(1.5f)).detach().view({1});
  policy::PpoConfig config;  // clip 0.2
  config.value_coef = 0;
  config.entropy_coef = 0;
  return ppo_loss(logits, torch::zeros({1}), torch::tensor({1L}), old, torch::tensor({adv}), torch::zeros({1}), config);
}

TEST(PpoLoss, ClipsAGainBeyondOnePlusEpsilonAndStopsItsGradient) {
  torch::Tensor logits;
  auto loss = ratio_one_and_a_half(1.f, logits);
  EXPECT_NEAR(loss.policy.item<float>(), -1.2f, 1e-5);  // min(1.5·1, 1.2·1)
  EXPECT_DOUBLE_EQ(loss.clip_fraction, 1.0);
  loss.policy.backward();
  EXPECT_NEAR(logits.grad().abs().sum().item<float>(), 0.f, 1e-7);
}

TEST(PpoLoss, DoesNotClipAPenaltyAndKeepsItsGradient) {
  torch::Tensor logits;
  auto loss = ratio_one_and_a_half(-1.f, logits);
  EXPECT_NEAR(loss.policy.item<float>(), 1.5f, 1e-5);  // min(1.5·(−1), 1.2·(−1)) = −1.5
  loss.policy.backward();
  EXPECT_GT(logits.grad().abs().sum().item<float>(), 1e-3);
}

TEST(PpoLoss, ValueAndEntropyTerms) {
  auto logits = torch::zeros({2, 4});
  policy::PpoConfig config;
  auto loss = ppo_loss(logits, torch::tensor({1.f, 0.f}), torch::tensor({0L, 1L}), torch::full({2}, std::log(0.25f)),
                       torch::zeros({2}), torch::tensor({3.f, 0.f}), config);
  EXPECT_NEAR(loss.value.item<float>(), 0.5f * 4.f / 2.f, 1e-5);
  EXPECT_NEAR(loss.entropy.item<float>(), std::log(4.f), 1e-5);
  EXPECT_NEAR(loss.total.item<float>(), 0.5f * 1.f - 0.01f * std::log(4.f), 1e-5);
}

TEST(Training, BehaviourCloningLowersTheLossOnAFixedBatchAndChangesTheParameters) {
  torch::manual_seed(3);
  policy::GoalReacherNet net(tiny_model());
  auto rollout = random_rollout(*net, 6, 4, 11);
  torch::optim::Adam adam(net->parameters(), torch::optim::AdamOptions(3e-3));
  auto g = at::detail::createCPUGenerator(5);
  const auto before = snapshot(*net);
  policy::PpoConfig config;
  const double first = bc_update(*net, adam, rollout, 1, 2, 0.5f, config, g).policy_loss;
  double last = first;
  for (int i = 0; i < 30; ++i) last = bc_update(*net, adam, rollout, 1, 2, 0.5f, config, g).policy_loss;
  EXPECT_LT(last, first * 0.8);
  const auto after = snapshot(*net);
  bool changed = false;
  for (std::size_t i = 0; i < before.size(); ++i) changed |= !torch::equal(before[i], after[i]);
  EXPECT_TRUE(changed);
}

TEST(Training, PpoUpdatesLowerTheSurrogateLossOnAFixedBatch) {
  torch::manual_seed(4);
  policy::GoalReacherNet net(tiny_model());
  auto rollout = random_rollout(*net, 6, 4, 12);
  torch::optim::Adam adam(net->parameters(), torch::optim::AdamOptions(1e-3));
  auto g = at::detail::createCPUGenerator(6);
  policy::PpoConfig config;
  auto loss_now = [&] {
    torch::NoGradGuard no_grad;
    auto gae = compute_gae(rollout.rewards, rollout.values, rollout.dones, rollout.last_value, config.gamma, config.tau);
    auto adv = gae.advantages;
    adv = (adv - adv.mean()) / (adv.std() + 1e-5);
    auto [logits, values] = net->act_sequence(rollout.steps, rollout.state0, rollout.T);
    return ppo_loss(logits, values, rollout.actions.reshape({-1}), rollout.log_probs.reshape({-1}), adv.reshape({-1}),
                    gae.returns.reshape({-1}), config)
        .total.item<double>();
  };
  const double before = loss_now();
  const auto params = snapshot(*net);
  for (int i = 0; i < 10; ++i) ppo_update(*net, adam, rollout, config, g);
  EXPECT_LT(loss_now(), before);
  EXPECT_FALSE(torch::equal(params[0], net->parameters()[0]));
}

// With a stop confidence, a stop below it becomes the most likely other action; a stop at or
// above it, and every other action, stays as the logits pick it. Sampling never stops below it.
TEST(Policy, AStopBelowTheStopConfidenceBecomesTheMostLikelyOtherAction) {
  using sim::nav::Action;
  // Rows' stop probabilities: 0.5 (turn right next), 0.9, and a forward row.
  const auto probs = torch::tensor({{0.5f, 0.1f, 0.15f, 0.25f}, {0.9f, 0.05f, 0.03f, 0.02f}, {0.2f, 0.7f, 0.05f, 0.05f}});
  const auto logits = probs.log();
  auto gen = at::detail::createCPUGenerator(3);
  const std::vector<Action> greedy{Action::kStop, Action::kStop, Action::kForward};
  EXPECT_EQ(policy::pick_actions(logits, false, gen), greedy);
  EXPECT_EQ(policy::pick_actions(logits, false, gen, 0.5f), greedy) << "0.5 is at the confidence";
  const std::vector<Action> confident{Action::kTurnRight, Action::kStop, Action::kForward};
  EXPECT_EQ(policy::pick_actions(logits, false, gen, 0.85f), confident);
  EXPECT_EQ(policy::pick_actions(logits, false, gen, 0.95f),
            (std::vector<Action>{Action::kTurnRight, Action::kForward, Action::kForward}));
  const auto rows = logits[0].repeat({2000, 1});
  int stops = 0, turns = 0;
  for (auto a : policy::pick_actions(rows, true, gen, 0.85f)) {
    stops += a == Action::kStop;
    turns += a == Action::kTurnRight;
  }
  EXPECT_EQ(stops, 0);
  EXPECT_GT(turns, 0);
  // A saturated row: stop's softmax is exactly 1 in float. Confidence 1 still turns it away.
  const auto saturated = torch::tensor({{40.f, 0.f, 0.f, 3.f}});
  ASSERT_EQ(torch::softmax(saturated, 1)[0][0].item<float>(), 1.f);
  EXPECT_EQ(policy::pick_actions(saturated, false, gen, 0.99f), std::vector<Action>{Action::kStop});
  EXPECT_EQ(policy::pick_actions(saturated, false, gen, 1.f), std::vector<Action>{Action::kTurnRight});
  EXPECT_THROW(policy::pick_actions(logits, false, gen, 1.5f), Error);
}

TEST(Policy, SequenceMatchesStepByStepWithResets) {
  torch::manual_seed(5);
  policy::GoalReacherNet net(tiny_model());
  net->eval();
  torch::NoGradGuard no_grad;
  const int T = 5, B = 3;
  auto steps = testing::random_input(T * B, 16, 21);
  auto h = torch::randn({B, 16});
  auto [logits, values] = net->act_sequence(steps, h, T);
  auto state = h;
  for (int t = 0; t < T; ++t) {
    auto out = net->act(steps.index(torch::arange(t * B, (t + 1) * B)), state);
    state = out.state;
    EXPECT_TRUE(torch::allclose(out.logits, logits.slice(0, t * B, (t + 1) * B), 1e-5, 1e-6));
    EXPECT_TRUE(torch::allclose(out.value, values.slice(0, t * B, (t + 1) * B), 1e-5, 1e-6));
  }
}

}  // namespace
}  // namespace segnav::models::rl
