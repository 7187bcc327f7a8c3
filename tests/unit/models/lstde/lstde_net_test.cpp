// L-sTDE's network and its observation encoder: the object-relation features, the layout gate, the
// masking of S and G and the random intervention, the layout input and the experience Z that a-bar
// keeps, the structural categories left out of w, and the layout-free inputs and their mask.
#include "models/lstde/lstde_net.h"

#include <gtest/gtest.h>

#include <set>

#include "sims/scene/categories.h"
#include "tests/unit/models/lstde/lstde_test_support.h"

namespace segnav::models::lstde {
namespace {

using test::batch;
using test::chairs_with_beds_prior;
using test::experience_model;
using test::K;
using test::tiny_model;
using test::uniform_prior;
using test::zero_abar_logits;

// `fact` with other values in w's goal row; S, G and the rest unchanged.
policy::PolicyInput with_other_layout(const policy::PolicyInput& fact) {
  const FeatureLayout at{K};
  auto other = fact;
  other.features = fact.features.clone();
  other.features.slice(1, at.goal_row(), at.goal_objects()).uniform_(0, 3);
  return other;
}

TEST(Lstde, ObjectRelationFeaturesReadCountAreaBearingAndDistance) {
  LstdeObservationEncoder encoder(tiny_model(), uniform_prior());
  const auto step = encoder.encode(batch(), torch::kCPU);
  auto s = step.input.features.slice(1, 0, K * kObjectFeatures).view({2, K, kObjectFeatures});
  const int chair = sim::category::kChair, wall = sim::category::kWall;
  EXPECT_NEAR(s[0][chair][0].item<float>(), 2.f / 3.f, 1e-6);  // two instances of max 3
  EXPECT_NEAR(s[0][chair][1].item<float>(), 0.5f, 1e-6);       // half the image
  EXPECT_LT(s[0][chair][2].item<float>(), -0.4f);               // on the left
  EXPECT_NEAR(s[0][chair][3].item<float>(), 0.2f, 1e-6);       // 2 m of 10
  EXPECT_GT(s[0][wall][2].item<float>(), 0.4f);                 // the wall on the right
  EXPECT_EQ(s[1][chair][1].item<float>(), 0.f);                 // env 1 sees no chair
  EXPECT_EQ(s[1][chair][3].item<float>(), 1.f);                 // at the far plane
  EXPECT_NEAR(s[1][wall][3].item<float>(), 0.4f, 1e-6);
  // The goal's own row repeats its S row.
  const FeatureLayout at{K};
  EXPECT_TRUE(torch::equal(step.input.features[0].slice(0, at.goal_objects(), at.pose()), s[0][chair]));
  EXPECT_EQ(step.input.category[0].item<long>(), chair);
}

TEST(Lstde, TheLayoutGateIsTheGoalRowOfTheExpectation) {
  LstdeObservationEncoder encoder(tiny_model(), uniform_prior());
  const auto step = encoder.encode(batch(), torch::kCPU);
  // Env 0 saw the chair with a wall: the chair's row moved towards the wall; env 1 saw no chair.
  const FeatureLayout at{K};
  const auto& row0 = step.goal_row[0];
  EXPECT_GT(row0[sim::category::kWall], row0[sim::category::kBed]);
  EXPECT_GT(step.gap[0], 0.0);
  EXPECT_NEAR(step.gap[1], 0.0, 1e-12);
  double sum = 0;
  for (double w : row0) sum += w;
  EXPECT_NEAR(sum, 1.0, 1e-9);
  EXPECT_NEAR(step.input.features[0][at.goal_row() + sim::category::kWall].item<float>(),
              row0[sim::category::kWall] * K, 1e-5);
  // The same view again (same pose cell) changes nothing: the memory Phi.
  const auto again = encoder.encode(batch(0), torch::kCPU);
  EXPECT_EQ(again.gap[0], 0.0);
  EXPECT_EQ(again.goal_row[0], row0);
}

TEST(Lstde, MaskedTrainingEpisodesZeroSAndG) {
  LstdeObservationEncoder masked(tiny_model(), uniform_prior());
  masked.set_episode_masking(1.f, 7);
  const auto step = masked.encode(batch(), torch::kCPU);
  const FeatureLayout at{K};
  EXPECT_EQ(step.input.features.slice(1, 0, at.goal_row()).abs().sum().item<float>(), 0.f);      // S
  EXPECT_EQ(step.input.features.slice(1, at.goal_objects(), at.pose()).abs().sum().item<float>(), 0.f);
  EXPECT_TRUE(torch::allclose(step.input.features.slice(1, at.goal_row(), at.goal_objects()),
                              torch::ones({2, K})));                                                // w: uniform
  EXPECT_EQ(step.input.category.abs().sum().item<long>(), 0);                                      // G
  // Depth and pose are not S: they stay.
  LstdeObservationEncoder plain(tiny_model(), uniform_prior());
  const auto fact = plain.encode(batch(), torch::kCPU);
  EXPECT_TRUE(torch::equal(step.input.visual, fact.input.visual));
  EXPECT_TRUE(torch::equal(step.input.features.slice(1, at.pose(), at.size()), fact.input.features.slice(1, at.pose(), at.size())));
  EXPECT_GT(fact.input.features.slice(1, 0, at.goal_row()).abs().sum().item<float>(), 0.f);
  // The zero intervention on the fact inputs is exactly what masked training saw.
  auto gen = at::detail::createCPUGenerator(1);
  const auto zero = plain.counterfactual(fact.input, Intervention::kZero, gen);
  EXPECT_TRUE(torch::equal(zero.features, step.input.features));
  EXPECT_TRUE(torch::equal(zero.category, step.input.category));
}

TEST(Lstde, MaskingRateIsPerEpisode) {
  LstdeObservationEncoder encoder(tiny_model(), uniform_prior());
  encoder.set_episode_masking(0.5f, 3);
  const FeatureLayout at{K};
  int masked = 0, episodes = 400;
  for (int e = 0; e < episodes; ++e) {
    const auto first = encoder.encode(batch(-1), torch::kCPU);
    const bool m0 = first.input.category[0].item<long>() == 0;
    masked += m0;
    // Within the episode the choice holds.
    const auto next = encoder.encode(batch(1), torch::kCPU);
    EXPECT_EQ(next.input.category[0].item<long>() == 0, m0);
    (void)at;
  }
  EXPECT_NEAR(static_cast<double>(masked) / episodes, 0.5, 0.1);
}

TEST(Lstde, RandomInterventionDrawsGoalsAndObjectsInRange) {
  LstdeObservationEncoder encoder(tiny_model(), uniform_prior());
  const auto fact = encoder.encode(batch(), torch::kCPU);
  auto gen = at::detail::createCPUGenerator(5);
  const FeatureLayout at{K};
  std::set<long> goals;
  for (int k = 0; k < 50; ++k) {
    const auto r = encoder.counterfactual(fact.input, Intervention::kRandom, gen);
    for (int i = 0; i < 2; ++i) {
      const long g = r.category[i].item<long>();
      EXPECT_TRUE(sim::is_goal_category(static_cast<sim::CategoryId>(g)));
      goals.insert(g);
      auto s = r.features[i].slice(0, 0, at.goal_row()).view({K, kObjectFeatures});
      EXPECT_TRUE(torch::equal(r.features[i].slice(0, at.goal_objects(), at.pose()), s[g]));
    }
    auto s = r.features.slice(1, 0, at.goal_row()).view({2, K, kObjectFeatures});
    EXPECT_GE(s.select(2, 0).min().item<float>(), 0.f);
    EXPECT_LE(s.select(2, 0).max().item<float>(), 1.f);
    EXPECT_GE(s.select(2, 2).min().item<float>(), -1.f);
    EXPECT_LE(s.select(2, 3).max().item<float>(), 1.f);
  }
  EXPECT_GE(goals.size(), 4u);
}

TEST(Lstde, MaskedInputsMakeTheNetworkBlindToObjects) {
  torch::manual_seed(0);
  LstdeNet net(tiny_model(), uniform_prior());
  LstdeObservationEncoder encoder(tiny_model(), uniform_prior());
  auto fact = encoder.encode(batch(), torch::kCPU).input;
  auto gen = at::detail::createCPUGenerator(1);
  auto zero = encoder.counterfactual(fact, Intervention::kZero, gen);
  // Change S and G of the fact inputs: the masked version of either is the same, so are its logits.
  auto other = fact;
  other.features = fact.features.clone();
  other.features.slice(1, 0, K * kObjectFeatures).uniform_(0, 1);
  other.category = torch::full_like(fact.category, sim::category::kBed);
  auto zero_other = encoder.counterfactual(other, Intervention::kZero, gen);
  torch::NoGradGuard no_grad;
  auto h = net->initial_state(2, torch::kCPU);
  EXPECT_TRUE(torch::allclose(net->act(zero, h).logits, net->act(zero_other, h).logits));
  net->act(fact, h);  // and the fact inputs run
}

// With model.layout_input, a-bar = pi(A | do(S, G), Z): the intervention (and masked training)
// replaces S and G but keeps w's goal row, and the network reads it on its own, so a-bar depends
// on the layout. Without it, the gate multiplies S = 0 and a-bar cannot see the layout.
TEST(Lstde, WithTheLayoutInputABarKeepsTheLayoutExpectation) {
  auto model = tiny_model();
  model.layout_input = true;
  LstdeObservationEncoder encoder(model, uniform_prior());
  const FeatureLayout at{K};
  auto fact = encoder.encode(batch(), torch::kCPU).input;
  auto w = [&](const policy::PolicyInput& in) { return in.features.slice(1, at.goal_row(), at.goal_objects()); };
  auto gen = at::detail::createCPUGenerator(1);
  for (auto how : {Intervention::kZero, Intervention::kRandom}) {
    const auto cf = encoder.counterfactual(fact, how, gen);
    EXPECT_TRUE(torch::equal(w(cf), w(fact))) << intervention_name(how);
  }
  const auto zero = encoder.counterfactual(fact, Intervention::kZero, gen);
  EXPECT_EQ(zero.features.slice(1, 0, at.goal_row()).abs().sum().item<float>(), 0.f);
  EXPECT_EQ(zero.category.abs().sum().item<long>(), 0);
  LstdeObservationEncoder masked(model, uniform_prior());
  masked.set_episode_masking(1.f, 7);
  EXPECT_TRUE(torch::equal(masked.encode(batch(), torch::kCPU).input.features, zero.features));

  // Two steps that differ only in w: a-bar differs with the layout input, not without it.
  const auto other = with_other_layout(fact);
  torch::manual_seed(0);
  LstdeNet with(model, uniform_prior());
  LstdeNet without(tiny_model(), uniform_prior());
  LstdeObservationEncoder plain(tiny_model(), uniform_prior());
  EXPECT_FALSE(torch::allclose(zero_abar_logits(with, encoder, fact), zero_abar_logits(with, encoder, other)));
  EXPECT_TRUE(torch::allclose(zero_abar_logits(without, plain, fact), zero_abar_logits(without, plain, other)));
}

torch::Tensor experience_of(const policy::PolicyInput& in) {
  const FeatureLayout at{K};
  return in.features.slice(1, at.experience(), at.size());
}

// Alg. 3, line 9: a-bar = pi(A | do(S = s-bar, G = g-bar), Z = Z_{s,g}). With the experience
// path, Z is computed once from the fact and a-bar's inputs carry that same tensor, whatever S
// and G become; a-bar therefore depends on w (through Z) and the masked training episodes see
// what a-bar sees.
TEST(Lstde, TheCounterfactualKeepsTheExperienceOfTheFact) {
  LstdeObservationEncoder encoder(experience_model(), uniform_prior());
  const FeatureLayout at{K};
  const auto fact = encoder.encode(batch(), torch::kCPU).input;
  ASSERT_GT(experience_of(fact).abs().sum().item<float>(), 0.f);
  auto gen = at::detail::createCPUGenerator(5);
  const auto zero = encoder.counterfactual(fact, Intervention::kZero, gen);
  const auto random = encoder.counterfactual(fact, Intervention::kRandom, gen);
  const auto random_again = encoder.counterfactual(fact, Intervention::kRandom, gen);
  for (const auto* cf : {&zero, &random, &random_again}) {
    EXPECT_TRUE(torch::equal(experience_of(*cf), experience_of(fact)));  // bit-identical
    EXPECT_TRUE(torch::equal(cf->features.slice(1, at.goal_row(), at.goal_objects()),
                             fact.features.slice(1, at.goal_row(), at.goal_objects())));
  }
  // S and G were replaced (by other values each time), Z was not.
  EXPECT_EQ(zero.features.slice(1, 0, at.goal_row()).abs().sum().item<float>(), 0.f);
  EXPECT_EQ(zero.category.abs().sum().item<long>(), 0);
  EXPECT_FALSE(torch::equal(random.features.slice(1, 0, at.goal_row()), random_again.features.slice(1, 0, at.goal_row())));
  EXPECT_FALSE(torch::equal(random.features.slice(1, 0, at.goal_row()), fact.features.slice(1, 0, at.goal_row())));
  // Setting III's masked episodes train on exactly a-bar's zero inputs.
  LstdeObservationEncoder masked(experience_model(), uniform_prior());
  masked.set_episode_masking(1.f, 7);
  const auto trained = masked.encode(batch(), torch::kCPU).input;
  EXPECT_TRUE(torch::equal(trained.features, zero.features));
  EXPECT_TRUE(torch::equal(trained.category, zero.category));

  // Another layout prior: same S and G, another w, so another Z and another a-bar.
  LstdeObservationEncoder other_layout(experience_model(), chairs_with_beds_prior());
  const auto fact_b = other_layout.encode(batch(), torch::kCPU).input;
  EXPECT_TRUE(torch::equal(fact_b.features.slice(1, 0, at.goal_row()), fact.features.slice(1, 0, at.goal_row())));
  EXPECT_TRUE(torch::equal(fact_b.category, fact.category));
  EXPECT_FALSE(torch::equal(experience_of(fact_b), experience_of(fact)));
  torch::manual_seed(0);
  LstdeNet net(experience_model(), uniform_prior());
  EXPECT_FALSE(torch::allclose(zero_abar_logits(net, encoder, fact), zero_abar_logits(net, other_layout, fact_b)));
  // Without the path (the files trained before it) do(S = 0) zeroes what the gate multiplies: the
  // same two layouts give the same a-bar.
  auto legacy_model = tiny_model();
  LstdeObservationEncoder legacy(legacy_model, uniform_prior()), legacy_b(legacy_model, chairs_with_beds_prior());
  torch::manual_seed(0);
  LstdeNet legacy_net(legacy_model, uniform_prior());
  EXPECT_TRUE(torch::allclose(zero_abar_logits(legacy_net, legacy, legacy.encode(batch(), torch::kCPU).input),
                              zero_abar_logits(legacy_net, legacy_b, legacy_b.encode(batch(), torch::kCPU).input)));
}

// With layout_objects_only the structural categories gate nothing, the row the panel shows sums to
// 1 over the object categories, and a uniform row is 1 on each of them.
TEST(Lstde, TheStructuralCategoriesAreLeftOutOfTheLayoutRow) {
  LstdeObservationEncoder encoder(experience_model(), chairs_with_beds_prior());
  const FeatureLayout at{K};
  const auto step = encoder.encode(batch(), torch::kCPU);
  const auto& row = step.goal_row[0];
  double total = 0;
  for (int c = 0; c < K; ++c) total += row[static_cast<std::size_t>(c)];
  EXPECT_NEAR(total, 1.0, 1e-6);  // the gate is float
  for (auto c : kStructuralCategories) {
    EXPECT_EQ(row[c], 0.0) << static_cast<int>(c);
    EXPECT_EQ(step.input.features[0][at.goal_row() + c].item<float>(), 0.f);
    EXPECT_EQ(step.input.features[0][at.experience() + c * kObjectFeatures + 1].item<float>(), 0.f);  // the wall's area
  }
  EXPECT_GT(row[sim::category::kBed], row[sim::category::kSofa]);
  const int objects = K - static_cast<int>(kStructuralCategories.size());
  EXPECT_EQ(encoder.object_count(), objects);
  const auto uniform = encoder.uniform_gate();
  EXPECT_FLOAT_EQ(uniform[sim::category::kChair], 1.f);
  EXPECT_EQ(uniform[sim::category::kWall], 0.f);
  // The wall's own S row stays on the direct path.
  EXPECT_GT(step.input.features[1][sim::category::kWall * kObjectFeatures + 1].item<float>(), 0.f);
}

// a_z-bar's inputs: w's goal row uniform, S, G, depth and pose factual; layout-masked training
// episodes see exactly them, per episode, apart from the S and G masking.
TEST(Lstde, WithoutTheLayoutWIsUniformAndSAndGStay) {
  auto model = tiny_model();
  model.layout_input = true;
  LstdeObservationEncoder encoder(model, uniform_prior());
  const FeatureLayout at{K};
  const auto fact = encoder.encode(batch(), torch::kCPU).input;
  const auto free = encoder.without_layout(fact);
  EXPECT_TRUE(torch::equal(free.features.slice(1, at.goal_row(), at.goal_objects()), torch::ones({2, K})));
  EXPECT_FALSE(torch::equal(fact.features.slice(1, at.goal_row(), at.goal_objects()), torch::ones({2, K})));
  EXPECT_TRUE(torch::equal(free.features.slice(1, 0, at.goal_row()), fact.features.slice(1, 0, at.goal_row())));
  EXPECT_TRUE(torch::equal(free.features.slice(1, at.goal_objects(), at.experience()),
                           fact.features.slice(1, at.goal_objects(), at.experience())));
  EXPECT_TRUE(torch::equal(free.category, fact.category));
  EXPECT_TRUE(torch::equal(free.visual, fact.visual));

  LstdeObservationEncoder masked(model, uniform_prior());
  masked.set_layout_masking(1.f, 3);
  EXPECT_TRUE(torch::equal(masked.encode(batch(), torch::kCPU).input.features, free.features));
  LstdeObservationEncoder half(model, uniform_prior());
  half.set_layout_masking(0.5f, 3);
  int without = 0, episodes = 400;
  for (int e = 0; e < episodes; ++e) {
    const auto first = half.encode(batch(-1), torch::kCPU).input;
    const bool uniform = torch::equal(first.features[0], free.features[0]);
    without += uniform;
    EXPECT_TRUE(torch::equal(first.category, fact.category));  // S and G untouched
    const auto next = half.encode(batch(1), torch::kCPU).input;
    EXPECT_EQ(next.features[0].slice(0, at.goal_row(), at.goal_objects()).eq(1.f).all().item<bool>(), uniform);
  }
  EXPECT_NEAR(static_cast<double>(without) / episodes, 0.5, 0.1);
}

}  // namespace
}  // namespace segnav::models::lstde
