// L-sTDE's layout estimator: digamma against a numeric derivative of ln Gamma, the closed-form
// Dirichlet KL against numeric integration (Beta densities) and its basic properties, and Alg. 1's
// updates: only new observations with the category in view move alpha_i, by n_{-i}; the gap is the
// sum of the categories' KLs; the expectation is alpha_i / sum(alpha_i).
#include "models/lstde/layout_estimator.h"

#include <gtest/gtest.h>

#include <cmath>
#include <vector>

#include "sims/core/check.h"

namespace segnav::models::lstde {
namespace {

TEST(LayoutEstimator, DigammaIsTheDerivativeOfLnGamma) {
  for (double x : {0.05, 0.3, 1.0, 2.5, 5.99, 6.0, 17.0, 250.0}) {
    const double h = 1e-5 * std::max(1.0, x);
    const double numeric = (std::lgamma(x + h) - std::lgamma(x - h)) / (2 * h);
    EXPECT_NEAR(digamma(x), numeric, 1e-6 * std::max(1.0, std::fabs(numeric))) << "x = " << x;
  }
  EXPECT_NEAR(digamma(1.0), -0.57721566490153286, 1e-12);  // minus the Euler-Mascheroni constant
  EXPECT_THROW(digamma(0.0), Error);
}

// KL(Beta(a1, a2) || Beta(b1, b2)) by the midpoint rule over (0, 1).
double numeric_beta_kl(double a1, double a2, double b1, double b2) {
  auto log_beta = [](double x, double y, double t) {
    return std::lgamma(x + y) - std::lgamma(x) - std::lgamma(y) + (x - 1) * std::log(t) + (y - 1) * std::log1p(-t);
  };
  const int n = 2000000;
  double kl = 0;
  for (int k = 0; k < n; ++k) {
    const double t = (k + 0.5) / n;
    const double lp = log_beta(a1, a2, t);
    kl += std::exp(lp) * (lp - log_beta(b1, b2, t));
  }
  return kl / n;
}

TEST(LayoutEstimator, DirichletKlMatchesNumericIntegrationAndIsZeroOnlyForEqualParameters) {
  for (const auto& [a, b] : std::vector<std::pair<std::vector<double>, std::vector<double>>>{
           {{2.0, 3.0}, {1.0, 1.0}}, {{5.0, 1.5}, {2.0, 2.0}}, {{1.2, 7.0}, {3.0, 4.0}}}) {
    EXPECT_NEAR(dirichlet_kl(a, b), numeric_beta_kl(a[0], a[1], b[0], b[1]), 1e-5) << a[0] << "," << a[1];
  }
  const std::vector<double> p = {1.0, 2.0, 3.0, 4.0}, q = {2.0, 2.0, 2.0, 2.0};
  EXPECT_NEAR(dirichlet_kl(p, p), 0.0, 1e-12);
  EXPECT_GT(dirichlet_kl(p, q), 0.0);
  EXPECT_GT(dirichlet_kl(q, p), 0.0);
  EXPECT_THROW(dirichlet_kl(p, std::vector<double>{1.0, 2.0}), Error);
  EXPECT_THROW(dirichlet_kl(std::vector<double>{0.0, 1.0}, std::vector<double>{1.0, 1.0}), Error);
}

TEST(LayoutEstimator, NewObservationsOfACategoryMoveItsDirichletByTheOthersCounts) {
  // Three categories; the prior says 0 and 1 are seen together often, 2 rarely.
  const auto prior = LayoutPrior::from_co_detections({{0, 8, 1}, {8, 0, 1}, {1, 1, 0}});
  EXPECT_DOUBLE_EQ(prior.alpha[0 * 3 + 1], 9.0);
  EXPECT_DOUBLE_EQ(prior.alpha[0 * 3 + 0], 1.0) << "the diagonal keeps the smoothing";
  LayoutEstimator le(prior);
  const std::vector<int> seen = {1, 0, 2};  // one of category 0 with two of category 2: atypical
  const auto u = le.observe(LayoutEstimator::pose_key(1.f, 2.f, 0.3f), seen);
  EXPECT_TRUE(u.new_observation);
  // Category 0: alpha_0 + n_{-0} = (1, 9, 2) + (0, 0, 2); category 1 not in view; category 2:
  // alpha_2 + n_{-2} = (2, 2, 1) + (1, 0, 0).
  EXPECT_EQ(le.alpha()[0 * 3 + 2], 4.0);
  EXPECT_EQ(le.alpha()[1 * 3 + 2], 2.0) << "a category not in view keeps its prior";
  EXPECT_EQ(le.alpha()[2 * 3 + 0], 3.0);
  EXPECT_EQ(le.alpha()[2 * 3 + 2], 1.0) << "a category's own count is not context";
  const std::vector<double> p0 = {1, 9, 4}, q0 = {1, 9, 2}, p2 = {3, 2, 1}, q2 = {2, 2, 1};
  EXPECT_NEAR(u.gap_per_category[0], dirichlet_kl(p0, q0), 1e-12);
  EXPECT_EQ(u.gap_per_category[1], 0.0);
  EXPECT_NEAR(u.gap, dirichlet_kl(p0, q0) + dirichlet_kl(p2, q2), 1e-12);
  EXPECT_NEAR(u.expectation[0 * 3 + 1], 9.0 / 14.0, 1e-12);
  // An atypical view gaps more than a typical one (both from the prior).
  LayoutEstimator typical(prior), atypical(prior);
  const double typical_gap = typical.observe(1, std::vector<int>{1, 2, 0}).gap;
  const double atypical_gap = atypical.observe(1, std::vector<int>{1, 0, 2}).gap;
  EXPECT_GT(atypical_gap, typical_gap);

  // The same observation again is in the memory: no update, no gap.
  const auto again = le.observe(LayoutEstimator::pose_key(1.05f, 2.05f, 0.31f), seen);
  EXPECT_FALSE(again.new_observation);
  EXPECT_EQ(again.gap, 0.0);
  EXPECT_EQ(le.alpha()[0 * 3 + 2], 4.0);
  // A new episode starts from the prior with an empty memory.
  le.reset();
  EXPECT_EQ(le.alpha(), prior.alpha);
  EXPECT_TRUE(le.observe(LayoutEstimator::pose_key(1.f, 2.f, 0.3f), seen).new_observation);
  EXPECT_THROW(le.observe(7, std::vector<int>{1, 0}), Error);
}

TEST(LayoutEstimator, StrengthScalesEachRowOfCountsBeforeSmoothing) {
  const std::vector<std::vector<double>> co{{9, 30, 10}, {30, 5, 0}, {10, 0, 2}};
  const auto raw = LayoutPrior::from_co_detections(co, 1.0);
  const auto scaled = LayoutPrior::from_co_detections(co, 1.0, 20.0);
  // Off-diagonal counts of row 0 (30, 10) become (15, 5); row 2's (10, 0) become (20, 0).
  EXPECT_DOUBLE_EQ(scaled.alpha[1], 16.0);
  EXPECT_DOUBLE_EQ(scaled.alpha[2], 6.0);
  EXPECT_DOUBLE_EQ(scaled.alpha[6], 21.0);
  EXPECT_DOUBLE_EQ(scaled.alpha[0], 1.0);  // the diagonal stays smoothing only
  EXPECT_DOUBLE_EQ(raw.alpha[1], 31.0);
  // The same observation moves the weaker prior further: a larger layout gap.
  LayoutEstimator strong(raw), weak(scaled);
  const std::vector<int> seen{1, 0, 3};
  EXPECT_GT(weak.observe(1, seen).gap, strong.observe(1, seen).gap);
  EXPECT_THROW(LayoutPrior::from_co_detections(co, 1.0, -1.0), Error);
}

TEST(LayoutEstimator, ThePriorReadsTheSceneStatsJson) {
  const auto prior = LayoutPrior::from_json({{"co_detections", {{4, 2}, {2, 3}}}}, 0.5);
  EXPECT_EQ(prior.categories, 2);
  EXPECT_DOUBLE_EQ(prior.alpha[1], 2.5);
  EXPECT_DOUBLE_EQ(prior.alpha[0], 0.5);
  EXPECT_THROW(LayoutPrior::from_json({{"layout", 1}}), Error);
  EXPECT_THROW(LayoutPrior::from_json({{"co_detections", {{1, 2}, {3}}}}), Error);
}

// Category c is a cue for goal g by its lift P(c | g) / P(c): 100 views, g in 10 of them, c1 in 20
// (8 with g: lift 4), c2 in 50 (6 with g: lift 1.2); a category seen nowhere has no cues.
TEST(LayoutEstimator, LayoutCuesAreTheCategoriesLiftedByTheGoal) {
  const nlohmann::json stats{{"observations", 100},
                             {"co_detections", {{10, 8, 6, 0}, {8, 20, 10, 0}, {6, 10, 50, 0}, {0, 0, 0, 0}}}};
  const auto cues = layout_cues(stats, 2.0);
  ASSERT_EQ(cues.size(), 4u);
  EXPECT_FLOAT_EQ(cues[0][1], 4.f);
  EXPECT_EQ(cues[0][2], 0.f) << "a lift of 1.2 is below the threshold";
  EXPECT_EQ(cues[0][0], 0.f) << "the goal is no cue for itself";
  EXPECT_FLOAT_EQ(cues[1][0], 4.f) << "lift is symmetric: (8 / 20) / (10 / 100)";
  EXPECT_EQ(cues[1][2], 0.f);  // (10 / 20) / (50 / 100) = 1
  EXPECT_EQ(cues[3], std::vector<float>(4, 0.f));
  EXPECT_FLOAT_EQ(layout_cues(stats, 1.1)[0][2], 1.2f);
  EXPECT_THROW(layout_cues(stats, 1.0), Error);
  EXPECT_THROW(layout_cues({{"co_detections", {{1}}}}, 2.0), Error);  // no "observations"
  EXPECT_THROW(layout_cues({{"observations", 0}, {"co_detections", {{1}}}}, 2.0), Error);
}

TEST(LayoutEstimator, PoseKeysSeparateCellsAndHeadings) {
  const auto k = LayoutEstimator::pose_key(1.f, 1.f, 0.f);
  EXPECT_EQ(k, LayoutEstimator::pose_key(1.1f, 1.1f, 0.1f));
  EXPECT_NE(k, LayoutEstimator::pose_key(1.3f, 1.f, 0.f));
  EXPECT_NE(k, LayoutEstimator::pose_key(1.f, 1.f, 1.f));
  EXPECT_EQ(LayoutEstimator::pose_key(-3.f, -2.f, static_cast<float>(2 * M_PI) + 0.1f), LayoutEstimator::pose_key(-3.f, -2.f, 0.1f));
}

}  // namespace
}  // namespace segnav::models::lstde
