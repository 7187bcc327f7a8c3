#include "models/lstde/layout_estimator.h"

#include <cmath>
#include <string>

#include "sims/core/check.h"

namespace segnav::models::lstde {

double digamma(double x) {
  SEGNAV_CHECK(x > 0, "digamma: x must be positive, got " + std::to_string(x));
  double result = 0;
  while (x < 10) {  // psi(x) = psi(x + 1) - 1/x
    result -= 1 / x;
    x += 1;
  }
  const double f = 1 / (x * x);
  // ln x - 1/(2x) - sum B_2k / (2k x^2k)
  return result + std::log(x) - 0.5 / x -
         f * (1.0 / 12 - f * (1.0 / 120 - f * (1.0 / 252 - f * (1.0 / 240 - f * (1.0 / 132)))));
}

double dirichlet_kl(std::span<const double> a, std::span<const double> b) {
  SEGNAV_CHECK(a.size() == b.size() && !a.empty(), "dirichlet_kl: parameter vectors of sizes " +
                                                       std::to_string(a.size()) + " and " + std::to_string(b.size()));
  double a0 = 0, b0 = 0, kl = 0;
  for (std::size_t j = 0; j < a.size(); ++j) {
    SEGNAV_CHECK(a[j] > 0 && b[j] > 0, "dirichlet_kl: every parameter must be positive");
    a0 += a[j];
    b0 += b[j];
  }
  const double psi_a0 = digamma(a0);
  kl = std::lgamma(a0) - std::lgamma(b0);
  for (std::size_t j = 0; j < a.size(); ++j)
    kl += std::lgamma(b[j]) - std::lgamma(a[j]) + (a[j] - b[j]) * (digamma(a[j]) - psi_a0);
  return kl;
}

LayoutPrior LayoutPrior::from_co_detections(const std::vector<std::vector<double>>& co, double smoothing,
                                            double strength) {
  SEGNAV_CHECK(smoothing > 0, "layout prior: smoothing must be positive");
  SEGNAV_CHECK(strength >= 0, "layout prior: strength must not be negative");
  LayoutPrior p;
  p.categories = static_cast<int>(co.size());
  p.alpha.assign(co.size() * co.size(), smoothing);
  for (std::size_t i = 0; i < co.size(); ++i) {
    SEGNAV_CHECK(co[i].size() == co.size(), "layout prior: row " + std::to_string(i) + " has " +
                                                std::to_string(co[i].size()) + " counts for " +
                                                std::to_string(co.size()) + " categories");
    double total = 0;
    for (std::size_t j = 0; j < co.size(); ++j) {
      SEGNAV_CHECK(co[i][j] >= 0, "layout prior: counts must not be negative");
      if (i != j) total += co[i][j];
    }
    const double scale = strength > 0 && total > 0 ? strength / total : 1.0;
    for (std::size_t j = 0; j < co.size(); ++j)
      if (i != j) p.alpha[i * co.size() + j] += scale * co[i][j];
  }
  return p;
}

LayoutPrior LayoutPrior::from_json(const nlohmann::json& stats, double smoothing, double strength) {
  SEGNAV_CHECK(stats.is_object() && stats.contains("co_detections") && stats["co_detections"].is_array(),
               "layout prior: expected {\"co_detections\": [[...], ...]} (segnav scene stats --per-observation)");
  try {
    return from_co_detections(stats["co_detections"].get<std::vector<std::vector<double>>>(), smoothing, strength);
  } catch (const nlohmann::json::exception& e) {
    throw Error(std::string("layout prior: co_detections must be a square array of numbers (") + e.what() + ")");
  }
}

std::vector<std::vector<float>> layout_cues(const nlohmann::json& stats, double min_lift) {
  SEGNAV_CHECK(min_lift > 1, "layout cues: the minimum lift must be above 1, got " + std::to_string(min_lift));
  SEGNAV_CHECK(stats.is_object() && stats.contains("observations") && stats["observations"].is_number(),
               "layout cues: the co-detection JSON has no \"observations\" (segnav scene stats --per-observation)");
  const auto prior = LayoutPrior::from_json(stats);  // checks the counts' shape
  const auto co = stats["co_detections"].get<std::vector<std::vector<double>>>();
  const double views = stats["observations"].get<double>();
  SEGNAV_CHECK(views > 0, "layout cues: \"observations\" must be positive");
  const auto k = static_cast<std::size_t>(prior.categories);
  std::vector<std::vector<float>> cues(k, std::vector<float>(k, 0.f));
  for (std::size_t g = 0; g < k; ++g) {
    if (!(co[g][g] > 0)) continue;
    for (std::size_t c = 0; c < k; ++c) {
      if (c == g || !(co[c][c] > 0)) continue;
      const double lift = (co[g][c] / co[g][g]) / (co[c][c] / views);
      if (lift >= min_lift) cues[g][c] = static_cast<float>(lift);
    }
  }
  return cues;
}

LayoutEstimator::LayoutEstimator(LayoutPrior prior) : prior_(std::move(prior)) {
  const auto k = static_cast<std::size_t>(prior_.categories);
  SEGNAV_CHECK(prior_.categories > 0 && prior_.alpha.size() == k * k,
               "layout estimator: the prior needs categories x categories parameters");
  for (double a : prior_.alpha) SEGNAV_CHECK(a > 0, "layout estimator: every prior parameter must be positive");
  reset();
}

void LayoutEstimator::reset() {
  alpha_ = prior_.alpha;
  memory_.clear();
}

LayoutUpdate LayoutEstimator::observe(std::uint64_t observation, std::span<const int> detections) {
  const auto k = static_cast<std::size_t>(prior_.categories);
  SEGNAV_CHECK(detections.size() == k, "layout estimator: " + std::to_string(detections.size()) +
                                           " detection counts for " + std::to_string(k) + " categories");
  for (int n : detections) SEGNAV_CHECK(n >= 0, "layout estimator: detection counts must not be negative");
  LayoutUpdate u;
  u.new_observation = !memory_.count(observation);
  u.gap_per_category.assign(k, 0.0);
  u.expectation.resize(k * k);
  std::vector<double> posterior(k);
  for (std::size_t i = 0; i < k; ++i) {
    const std::span<double> prior(alpha_.data() + i * k, k);
    if (u.new_observation && detections[i] > 0) {
      for (std::size_t j = 0; j < k; ++j) posterior[j] = prior[j] + (j == i ? 0 : detections[j]);  // alpha_i + n_{-i}
      u.gap_per_category[i] = dirichlet_kl(posterior, prior);
      std::copy(posterior.begin(), posterior.end(), prior.begin());  // alpha_i^{t+1}
    }
    double sum = 0;
    for (double a : prior) sum += a;
    for (std::size_t j = 0; j < k; ++j) u.expectation[i * k + j] = prior[j] / sum;  // E[theta_i,j]
    u.gap += u.gap_per_category[i];
  }
  memory_.insert(observation);
  return u;
}

std::uint64_t LayoutEstimator::pose_key(float x, float z, float yaw, float cell_m, int yaw_bins) {
  const auto ix = static_cast<std::int64_t>(std::floor(x / cell_m)), iz = static_cast<std::int64_t>(std::floor(z / cell_m));
  const double turn = yaw / (2 * M_PI);
  const auto sector = static_cast<std::int64_t>(std::floor((turn - std::floor(turn)) * yaw_bins)) % yaw_bins;
  // 28 bits per coordinate (cells of a few km) and 8 for the sector.
  return (static_cast<std::uint64_t>(ix & 0xFFFFFFF) << 36) | (static_cast<std::uint64_t>(iz & 0xFFFFFFF) << 8) |
         static_cast<std::uint64_t>(sector & 0xFF);
}

}  // namespace segnav::models::lstde
