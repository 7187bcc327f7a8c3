// The L-sTDE agent: sTDE's forms and ReLU gate, greedy or sampled actions, navigating without the
// layout, the shipped files it loads, and the a-bar it runs for the live layout panel.
#include "models/lstde/lstde_agent.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdint>
#include <set>
#include <vector>

#include "models/policy/policy.h"
#include "sims/core/check.h"
#include "sims/scene/categories.h"
#include "tests/unit/models/lstde/lstde_test_support.h"

namespace segnav::models::lstde {
namespace {

using test::batch;
using test::chairs_with_beds_prior;
using test::experience_model;
using test::shipped_config;
using test::tiny_model;
using test::uniform_prior;
using test::zero_abar_logits;

TEST(Lstde, StdeSubtractsTheCounterfactualAboveEpsilonOnly) {
  auto a = torch::tensor({{1.f, 2.f, 0.f, -1.f}, {0.5f, 0.f, 3.f, 1.f}});
  auto abar = torch::tensor({{2.f, 0.f, 1.f, 1.f}, {1.f, 1.f, 1.f, 1.f}});
  auto gap = torch::tensor({1.5f, 3.0f});
  auto out = stde_logits(a, abar, gap, 2.0);
  EXPECT_TRUE(torch::allclose(out[0], a[0]));                         // D <= epsilon: a unchanged
  EXPECT_TRUE(torch::allclose(out[1], a[1] - 1.0f * abar[1]));       // ReLU(3 - 2) = 1
  auto exact = stde_logits(a, abar, torch::tensor({2.0f, 2.0f}), 2.0);
  EXPECT_TRUE(torch::allclose(exact, a));                             // the gate opens above epsilon
  auto big = stde_logits(a, abar, torch::tensor({4.5f, 4.5f}), 2.0);
  EXPECT_TRUE(torch::allclose(big, a - 2.5f * abar));
}

TEST(Lstde, TheReleasedStdeFormPushesAAwayFromABarWithACappedWeight) {
  auto a = torch::tensor({{1.f, 2.f, 0.f, -1.f}, {0.5f, 0.f, 3.f, 1.f}});
  auto abar = torch::tensor({{2.f, 0.f, 1.f, 1.f}, {1.f, 1.f, 1.f, 1.f}});
  // Below epsilon: a unchanged. Above: a + s (a - abar), s = min(D - epsilon, 0.8).
  auto out = stde_logits(a, abar, torch::tensor({1.5f, 2.5f}), 2.0, StdeForm::kReleased, kReleasedMaxWeight);
  EXPECT_TRUE(torch::allclose(out[0], a[0]));
  EXPECT_TRUE(torch::allclose(out[1], a[1] + 0.5f * (a[1] - abar[1])));
  auto capped = stde_logits(a, abar, torch::tensor({9.f, 9.f}), 2.0, StdeForm::kReleased, kReleasedMaxWeight);
  EXPECT_TRUE(torch::allclose(capped, 1.8f * a - 0.8f * abar));
  // Where a-bar equals a the released form keeps a's choice at any weight; the paper's form with
  // s > 1 reverses it.
  EXPECT_TRUE(torch::equal(stde_logits(a, a, torch::tensor({9.f, 9.f}), 2.0, StdeForm::kReleased, 1e6).argmax(1),
                           a.argmax(1)));
  EXPECT_TRUE(torch::equal(stde_logits(a, a, torch::tensor({9.f, 9.f}), 2.0).argmax(1), a.argmin(1)));
  // A cap applies to the paper's form too.
  EXPECT_TRUE(torch::allclose(stde_logits(a, abar, torch::tensor({9.f, 9.f}), 2.0, StdeForm::kPaper, 0.5),
                              a - 0.5f * abar));
  EXPECT_EQ(stde_form_from_name("released"), StdeForm::kReleased);
  EXPECT_THROW(stde_form_from_name("tde"), Error);
}

TEST(Lstde, TheLayoutStdeFormMovesAToTheLayoutFreeLogitsByTheGap) {
  auto a = torch::tensor({{1.f, 2.f, 0.f, -1.f}, {0.5f, 0.f, 3.f, 1.f}});
  auto free = torch::tensor({{2.f, 0.f, 1.f, 1.f}, {1.f, 1.f, 1.f, 1.f}});
  // Below epsilon: a. Above: a - s (a - a_z-bar), s = min(D - epsilon, 1): at the cap, a_z-bar itself.
  const double cap = default_max_weight(StdeForm::kLayout);
  EXPECT_EQ(cap, 1.0);
  auto out = stde_logits(a, free, torch::tensor({1.5f, 2.25f}), 2.0, StdeForm::kLayout, cap);
  EXPECT_TRUE(torch::allclose(out[0], a[0]));
  EXPECT_TRUE(torch::allclose(out[1], 0.75f * a[1] + 0.25f * free[1]));
  EXPECT_TRUE(torch::allclose(stde_logits(a, free, torch::tensor({9.f, 9.f}), 2.0, StdeForm::kLayout, cap), free));
  EXPECT_EQ(stde_form_from_name("layout"), StdeForm::kLayout);
  EXPECT_EQ(navigate_from_name("a-nolayout"), Navigate::kLayoutFree);
}

// Learned agents take the most likely action, or with sampling one drawn from the softmax: the
// draws follow its probabilities and repeat with the seed.
TEST(Lstde, TheAgentTakesTheMostLikelyActionOrSamplesFromTheSoftmax) {
  constexpr int kRows = 4000;
  const auto logits = torch::tensor({0.f, 0.f, 3.f, 0.f}).repeat({kRows, 1});
  auto gen = at::detail::createCPUGenerator(5);
  for (auto a : policy::pick_actions(logits, false, gen)) EXPECT_EQ(static_cast<int>(a), 2);
  const auto drawn = policy::pick_actions(logits, true, gen);
  std::vector<int> counts(4, 0);
  for (auto a : drawn) ++counts[static_cast<std::size_t>(a)];
  const double p_best = std::exp(3.0) / (std::exp(3.0) + 3.0);  // 0.870
  EXPECT_NEAR(counts[2] / double(kRows), p_best, 0.02);
  for (int a : {0, 1, 3}) EXPECT_NEAR(counts[static_cast<std::size_t>(a)] / double(kRows), (1 - p_best) / 3, 0.015) << a;
  auto same = at::detail::createCPUGenerator(5);
  policy::pick_actions(logits, false, same);  // the most likely action draws nothing
  EXPECT_EQ(policy::pick_actions(logits, true, same), drawn);

  // Through the agent: every call starts an episode on the same frames, so the logits repeat; the
  // greedy agent repeats its action, the sampling one does not.
  torch::manual_seed(3);
  LstdeNet net(tiny_model(), uniform_prior());
  std::set<int> greedy, sampled;
  for (bool sample : {false, true}) {
    LstdeAgentOptions o;
    o.sample = sample;
    LstdeAgent agent(net, nullptr, o);
    for (int k = 0; k < 40; ++k) (sample ? sampled : greedy).insert(static_cast<int>(agent.act(batch())[0]));
  }
  EXPECT_EQ(greedy.size(), 1u);
  EXPECT_GT(sampled.size(), 1u);
}

// Navigating without the layout acts on a_z-bar: the fact model's logits on without_layout's
// inputs; the layout form of sTDE acts on a below epsilon and on a_z-bar once s reaches its cap.
TEST(Lstde, TheAgentWithoutTheLayoutActsOnTheLayoutFreeLogits) {
  auto model = tiny_model();
  model.layout_input = true;
  LstdeObservationEncoder encoder(model, uniform_prior());
  const auto fact = encoder.encode(batch(), torch::kCPU).input;
  const auto free = encoder.without_layout(fact);
  // A network whose a and a_z-bar pick different actions in env 0.
  LstdeNet net{nullptr};
  long with_layout = 0, without = 0;
  for (int seed = 0; seed < 200 && with_layout == without; ++seed) {
    torch::manual_seed(static_cast<std::uint64_t>(seed));
    net = LstdeNet(model, uniform_prior());
    torch::NoGradGuard no_grad;
    const auto h = net->initial_state(2, torch::kCPU);
    with_layout = net->act(fact, h).logits.argmax(1)[0].item<long>();
    without = net->act(free, h).logits.argmax(1)[0].item<long>();
  }
  ASSERT_NE(with_layout, without);
  auto first_action = [&](Navigate navigate, StdeForm form, double epsilon) {
    LstdeAgentOptions o;
    o.navigate = navigate;
    o.stde_form = form;
    o.epsilon = epsilon;
    LstdeAgent agent(net, nullptr, o);
    return static_cast<long>(agent.act(batch())[0]);
  };
  EXPECT_EQ(first_action(Navigate::kFact, StdeForm::kPaper, 2.0), with_layout);
  EXPECT_EQ(first_action(Navigate::kLayoutFree, StdeForm::kPaper, 2.0), without);
  EXPECT_EQ(first_action(Navigate::kStde, StdeForm::kLayout, 1e9), with_layout);   // gap below epsilon
  EXPECT_EQ(first_action(Navigate::kStde, StdeForm::kLayout, -1e9), without);      // s at its cap of 1
}

// The apartment files were trained before the experience path: they load without it (S gated,
// a-bar's Z zeroed with S) and act as they were trained.
TEST(Lstde, TheApartmentFilesLoadWithoutTheExperiencePath) {
  for (const char* file : {"lstde.pt", "lstde_seed1.pt", "lstde_setting_i.pt", "lstde_setting_ii.pt"}) {
    const auto c = shipped_config(file);
    EXPECT_FALSE(c.model.experience_path) << file;
    EXPECT_FALSE(c.model.layout_objects_only) << file;
  }
  auto net = load_lstde_net(std::string(SEGNAV_SOURCE_DIR) + "/models/checkpoints/lstde.pt", "cpu");
  LstdeAgent agent(net, nullptr, {});
  EXPECT_EQ(agent.act(batch()).size(), 2u);
}

// The files trained with the experience path (lstde_experience*.pt, apartments): S and Z split, w
// over objects, and a-bar's Z the fact's, so that a-bar moves with w while S and G are intervened.
TEST(Lstde, TheExperienceFilesKeepTheFactsZInABar) {
  for (const char* file : {"lstde_experience_iii.pt", "lstde_experience_iii_seed1.pt", "lstde_experience_i.pt",
                           "lstde_experience_ii.pt"}) {
    auto net = load_lstde_net(std::string(SEGNAV_SOURCE_DIR) + "/models/checkpoints/" + file, "cpu");
    ASSERT_TRUE(net->config().experience_path) << file;
    EXPECT_TRUE(net->config().layout_objects_only) << file;
    LstdeObservationEncoder encoder(net->config(), net->prior()), other(net->config(), chairs_with_beds_prior());
    const auto fact = encoder.encode(batch(), torch::kCPU).input, fact_b = other.encode(batch(), torch::kCPU).input;
    const auto moved = zero_abar_logits(net, encoder, fact) - zero_abar_logits(net, other, fact_b);
    EXPECT_GT(moved.abs().max().item<float>(), 1e-4f) << file;
  }
  EXPECT_EQ(shipped_config("lstde_experience_ii.pt").training_mask_probability(), 1.f);
  EXPECT_EQ(shipped_config("lstde_experience_i.pt").training_mask_probability(), 0.f);
  EXPECT_EQ(shipped_config("lstde_experience_iii_seed1.pt").train.seed, 1u);
}

// Watching a-bar (the live layout panel) runs it beside a without changing a's actions; both
// distributions sum to 1 over the actions.
TEST(Lstde, WatchingTheCounterfactualLeavesTheFactsActionsAlone) {
  torch::manual_seed(4);
  LstdeNet net(experience_model(), uniform_prior());
  LstdeAgentOptions plain_options, watched_options;
  watched_options.watch_counterfactual = true;
  LstdeAgent plain(net, nullptr, plain_options), watched(net, nullptr, watched_options);
  for (int step = 0; step < 3; ++step) {
    const auto obs = batch(step == 0 ? -1 : 1);
    EXPECT_EQ(plain.act(obs), watched.act(obs));
    EXPECT_TRUE(plain.layout()[0].counterfactual_probs.empty());
    for (const auto* probs : {&watched.layout()[0].fact_probs, &watched.layout()[0].counterfactual_probs}) {
      ASSERT_EQ(probs->size(), 4u);
      double total = 0;
      for (double p : *probs) total += p;
      EXPECT_NEAR(total, 1.0, 1e-9);
    }
    EXPECT_EQ(watched.layout()[0].fact_probs, plain.layout()[0].fact_probs);
  }
}

}  // namespace
}  // namespace segnav::models::lstde
