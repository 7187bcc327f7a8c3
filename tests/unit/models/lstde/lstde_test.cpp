// L-sTDE's model side: the object-relation features from semantics, depth and instance counts;
// the encoder's masking of S and G (setting III's training, a-bar's zero intervention) and its
// random intervention; the layout gate and the layout input that a-bar keeps; the layout-free
// inputs and their training mask; the experience Z that a-bar keeps from the fact; the structural
// categories left out of w; sTDE's formulae and ReLU gate; the agent's greedy or sampled actions and
// the a-bar it runs for the panel; the config's settings.
#include <gtest/gtest.h>

#include <cmath>
#include <set>

#include "models/core/checkpoint.h"
#include "models/lstde/lstde_agent.h"
#include "models/lstde/lstde_config.h"
#include "models/lstde/lstde_net.h"
#include "models/lstde/lstde_training.h"
#include "sims/core/check.h"
#include "sims/env/co_detection.h"
#include "sims/env/observations.h"
#include "sims/scene/categories.h"

namespace segnav::models::lstde {
namespace {

constexpr int K = sim::kCategoryCount;
constexpr int kSide = 8;

LstdeModelConfig tiny_model() {
  LstdeModelConfig m;
  m.resolution = 16;
  m.base_channels = 4;
  m.compress_channels = 4;
  m.visual_dim = 8;
  m.object_dim = 8;
  m.hidden_size = 16;
  m.category_embedding = 4;
  m.action_embedding = 4;
  return m;
}

LayoutPrior uniform_prior() {
  std::vector<std::vector<double>> co(K, std::vector<double>(K, 1.0));
  return LayoutPrior::from_co_detections(co);
}

// Two environments on an 8 x 8 camera: env 0 sees a chair (id 3) in its left half at 2 m and two
// chair instances; env 1 sees nothing but walls (id 1) at 4 m. Both look for a chair.
sim::env::ObservationBatch batch(int previous_action = -1) {
  sim::task::TaskConfig task = sim::task::TaskConfig::objectnav();
  task.camera.width = task.camera.height = kSide;
  sim::env::ObservationBatch obs;
  obs.envs = 2;
  obs.height = obs.width = kSide;
  for (const auto& spec : sim::env::resolve_sensors(task, LstdeObservationEncoder::sensors()))
    obs.sensors[spec.name] = sim::env::SensorBuffer(spec, 2);
  auto semantic = obs.get<std::uint8_t>("semantic");
  auto depth = obs.get<float>("depth");
  for (int y = 0; y < kSide; ++y)
    for (int x = 0; x < kSide; ++x) {
      const int p = y * kSide + x;
      semantic[p] = x < kSide / 2 ? sim::category::kChair : sim::category::kWall;
      depth[p] = 2.f;
      semantic[kSide * kSide + p] = sim::category::kWall;
      depth[kSide * kSide + p] = 4.f;
    }
  auto detections = obs.get<std::int32_t>("detections");
  std::fill(detections.begin(), detections.end(), 0);
  detections[sim::category::kChair] = 2;
  detections[sim::category::kWall] = 1;
  detections[K + sim::category::kWall] = 1;
  for (auto& g : obs.get<std::int32_t>("goal_category")) g = sim::category::kChair;
  for (auto& a : obs.get<std::int32_t>("previous_action")) a = previous_action;
  auto gps = obs.get<float>("gps_compass");
  std::fill(gps.begin(), gps.end(), 0.f);
  obs.active = {1, 1};
  obs.episode_start = {1, 1};
  return obs;
}

// `fact` with other values in w's goal row; S, G and the rest unchanged.
policy::PolicyInput with_other_layout(const policy::PolicyInput& fact) {
  const FeatureLayout at{K};
  auto other = fact;
  other.features = fact.features.clone();
  other.features.slice(1, at.goal_row(), at.goal_objects()).uniform_(0, 3);
  return other;
}

// a-bar's logits under the zero intervention at the first step of an episode.
torch::Tensor zero_abar_logits(LstdeNet& net, const LstdeObservationEncoder& encoder, const policy::PolicyInput& fact) {
  auto gen = at::detail::createCPUGenerator(1);
  torch::NoGradGuard no_grad;
  const auto abar = encoder.counterfactual(fact, Intervention::kZero, gen);
  return net->act(abar, net->initial_state(static_cast<int>(fact.features.size(0)), torch::kCPU)).logits;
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

LstdeModelConfig experience_model() {
  auto m = tiny_model();
  m.experience_path = true;
  m.layout_objects_only = true;
  return m;
}

// A prior in which chairs are mostly seen with beds: w's chair row differs from uniform_prior's.
LayoutPrior chairs_with_beds_prior() {
  std::vector<std::vector<double>> co(K, std::vector<double>(K, 1.0));
  co[sim::category::kChair][sim::category::kBed] = 60.0;
  return LayoutPrior::from_co_detections(co);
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

TEST(Lstde, PredictedDetectionsCountConnectedRegions) {
  // 16 x 16 walls with two chair blocks of 5 x 4 pixels and a 2 x 2 speck (too small), and a
  // bed touching the first chair (a region of its own).
  const int side = 16;
  std::vector<std::uint8_t> map(side * side, sim::category::kWall);
  auto fill = [&](int x0, int y0, int w, int h, std::uint8_t c) {
    for (int y = y0; y < y0 + h; ++y)
      for (int x = x0; x < x0 + w; ++x) map[static_cast<std::size_t>(y * side + x)] = c;
  };
  fill(0, 0, 5, 4, sim::category::kChair);
  fill(8, 8, 5, 4, sim::category::kChair);
  fill(14, 0, 2, 2, sim::category::kChair);
  fill(5, 0, 4, 4, sim::category::kBed);
  const auto n = sim::env::detections_in_category_map(map.data(), side, side, 16);
  EXPECT_EQ(n[sim::category::kChair], 2);
  EXPECT_EQ(n[sim::category::kBed], 1);
  EXPECT_EQ(n[sim::category::kWall], 1);  // one connected wall region
  EXPECT_EQ(n[sim::category::kSofa], 0);
}

TEST(Lstde, ConfigSettingsAndErrors) {
  LstdeConfig c;
  EXPECT_EQ(c.training_mask_probability(), 0.5f);
  c.setting = Setting::kI;
  EXPECT_EQ(c.training_mask_probability(), 0.f);
  c.setting = Setting::kII;
  EXPECT_EQ(c.training_mask_probability(), 1.f);
  auto json = c.to_json();
  EXPECT_EQ(json["setting"], "II");
  EXPECT_EQ(LstdeConfig::from_json(json).setting, Setting::kII);
  json["setting"] = "IV";
  EXPECT_THROW(LstdeConfig::from_json(json), Error);
  auto bad = c.to_json();
  bad["mask_probability"] = 1.5;
  EXPECT_THROW(LstdeConfig::from_json(bad), Error);
  auto unknown = c.to_json();
  unknown["model"]["layers"] = 3;
  EXPECT_THROW(LstdeConfig::from_json(unknown), Error);
  EXPECT_EQ(LstdeConfig{}.task.kind, sim::task::TaskKind::kObjectNav);
  EXPECT_FALSE(LstdeConfig{}.task.rgb);
  EXPECT_THROW(navigate_from_name("fact"), Error);
  EXPECT_THROW(intervention_from_name("ones"), Error);
  auto lift = c.to_json();
  lift["teacher_cue_min_lift"] = 1.0;
  EXPECT_THROW(LstdeConfig::from_json(lift), Error);
  EXPECT_THROW(LstdeConfig{}.teacher_cues(), Error) << "no prior counts yet";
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

// The config a shipped checkpoint (models/checkpoints/FILE) was trained with.
LstdeConfig shipped_config(const std::string& file) {
  const std::string path = std::string(SEGNAV_SOURCE_DIR) + "/models/checkpoints/" + file;
  return LstdeConfig::from_json(rl::checkpoint_config(path, "lstde", {}, false));
}

// Each shipped checkpoint names its teacher, and the experiment's teacher row is built from it: the
// exploring oracle for lstde.pt; the layout-guided oracle where the config names it, with the
// checkpoint's own prior, whose cues for a toilet are bathroom furniture.
TEST(Lstde, TheTeacherOfACheckpointIsTheOneItWasTrainedWith) {
  EXPECT_EQ(make_teacher_agent(shipped_config("lstde.pt"), 1)->name(), "explorer");
  auto layout = shipped_config("lstde.pt");
  layout.train.teacher = "layout_explorer";
  EXPECT_EQ(make_teacher_agent(layout, 1)->name(), "layout-explorer");
  const auto cues = layout.teacher_cues();
  const auto& toilet = cues.at(sim::category::kToilet);
  for (auto c : {sim::category::kTowel, sim::category::kShower}) EXPECT_GT(toilet.at(c), 2.f) << int(c);
  for (auto c : {sim::category::kWall, sim::category::kFloor, sim::category::kDoor}) EXPECT_EQ(toilet.at(c), 0.f) << int(c);
}

// train.teacher "frontier_explorer" labels the DAgger steps (the house configs' teacher); PPO's
// rollouts do not call the teacher, whose labels train DAgger alone.
TEST(Lstde, TheFrontierTeacherLabelsDaggerAndPpoSkipsIt) {
  auto train = [](long long dagger_steps) {
    LstdeTrainOptions o;
    o.config.model = tiny_model();
    o.config.prior_scenes = "train:2";
    o.config.prior_frames = 4;
    auto& t = o.config.train;
    t.scenes = "train:2";
    t.envs = 2;
    t.rollout_steps = 16;
    t.threads = 1;
    t.teacher = "frontier_explorer";
    t.dagger_steps = dagger_steps;
    t.dagger_beta_steps = std::max(1LL, dagger_steps);
    t.bc_lr_decay_start = 0;
    t.ppo_steps = 64;
    o.max_updates = 2;
    return train_lstde(o);
  };
  const auto dagger = train(64);
  EXPECT_EQ(dagger.last.phase, "dagger");
  EXPECT_GE(dagger.last.accuracy, 0.0);
  EXPECT_LE(dagger.last.accuracy, 1.0);
  const auto ppo = train(0);
  EXPECT_EQ(ppo.last.phase, "ppo");
  EXPECT_LT(ppo.last.phases.teacher, 0.1 * dagger.last.phases.teacher)
      << "dagger " << dagger.last.phases.teacher << " s, ppo " << ppo.last.phases.teacher << " s";
  EXPECT_EQ(make_teacher_agent(LstdeConfig::from_json({{"train", {{"teacher", "frontier_explorer"}}}}), 1)->name(),
            "frontier-explorer");
}

// Table 1's settings I and II have three training seeds each: the fact models were trained
// unmasked, the counterfactual models pi-bar with S and G always masked, each with its own seed.
TEST(Lstde, TheSettingIAndIIFilesAreThreeSeedsOfTheirSetting) {
  const std::vector<std::pair<std::string, Setting>> files = {
      {"lstde_setting_i", Setting::kI}, {"lstde_setting_ii", Setting::kII}};
  for (const auto& [stem, setting] : files) {
    for (int seed : {0, 1, 2}) {
      const std::string file = stem + (seed == 0 ? "" : "_seed" + std::to_string(seed)) + ".pt";
      const auto c = shipped_config(file);
      EXPECT_EQ(c.setting, setting) << file;
      EXPECT_EQ(c.train.seed, static_cast<std::uint64_t>(seed)) << file;
      EXPECT_EQ(c.training_mask_probability(), setting == Setting::kI ? 0.f : 1.f) << file;
    }
  }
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
