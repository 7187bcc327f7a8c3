#include "sims/task/confusion_matrix.h"

#include <algorithm>
#include <random>

#include <cmath>
#include <limits>
#include <string>

#include "sims/core/check.h"
#include "sims/scene/categories.h"

namespace segnav::sim::task {

void ConfusionMatrix::add(const std::uint8_t* predicted, const std::uint8_t* truth, std::size_t n) {
  for (std::size_t i = 0; i < n; ++i) {
    const int t = truth[i], p = predicted[i];
    if (t >= kClasses || p >= kClasses) [[unlikely]] {
      // Unlabeled truth (mpcat40 41) is not a class: skipped like void.
      SEGNAV_CHECK(t == category::kUnlabeled && p < kClasses,
                   "confusion matrix: pixel " + std::to_string(i) + " has truth " + std::to_string(t) +
                       ", prediction " + std::to_string(p) + " (ids must be 0..40)");
      continue;
    }
    if (t == category::kVoid) continue;
    ++counts_[index(t, p)];
  }
}

void ConfusionMatrix::merge(const ConfusionMatrix& other) {
  for (std::size_t i = 0; i < counts_.size(); ++i) counts_[i] += other.counts_[i];
}

long long ConfusionMatrix::truth_pixels(int category) const {
  SEGNAV_ASSERT(category >= 0 && category < kClasses);
  long long n = 0;
  for (int p = 0; p < kClasses; ++p) n += count(category, p);
  return n;
}

double ConfusionMatrix::iou(int category) const {
  SEGNAV_ASSERT(category >= 0 && category < kClasses);
  if (category == category::kVoid) return std::numeric_limits<double>::quiet_NaN();
  long long predicted = 0;
  for (int t = 0; t < kClasses; ++t) predicted += count(t, category);
  const long long tp = count(category, category);
  const long long union_ = truth_pixels(category) + predicted - tp;
  if (union_ == 0) return std::numeric_limits<double>::quiet_NaN();
  return static_cast<double>(tp) / static_cast<double>(union_);
}

double ConfusionMatrix::mean_iou(const std::vector<int>& categories) const {
  double sum = 0;
  int n = 0;
  for (int c : categories)
    if (c != category::kVoid && truth_pixels(c) > 0) {
      sum += iou(c);
      ++n;
    }
  return n == 0 ? std::numeric_limits<double>::quiet_NaN() : sum / n;
}

double ConfusionMatrix::pixel_accuracy() const {
  long long correct = 0, total = 0;
  for (int t = 1; t < kClasses; ++t) {
    correct += count(t, t);
    total += truth_pixels(t);
  }
  return total == 0 ? std::numeric_limits<double>::quiet_NaN() : static_cast<double>(correct) / static_cast<double>(total);
}

nlohmann::json bootstrap_miou(const std::vector<ConfusionMatrix>& clusters) {
  constexpr int kSamples = 1000;
  std::vector<int> goal(kGoalCategories.begin(), kGoalCategories.end()), all;
  for (int c = 1; c < ConfusionMatrix::kClasses; ++c) all.push_back(c);
  ConfusionMatrix pooled;
  for (const auto& m : clusters) pooled.merge(m);
  auto interval = [&](const std::vector<int>& categories, std::vector<double> samples) -> nlohmann::json {
    const double mean = pooled.mean_iou(categories);
    samples.erase(std::remove_if(samples.begin(), samples.end(), [](double v) { return std::isnan(v); }), samples.end());
    if (std::isnan(mean) || samples.empty()) return {{"mean", nullptr}, {"low", nullptr}, {"high", nullptr}};
    std::sort(samples.begin(), samples.end());
    const auto at = [&](double q) { return samples[static_cast<std::size_t>(q * static_cast<double>(samples.size() - 1))]; };
    return {{"mean", mean}, {"low", at(0.025)}, {"high", at(0.975)}};
  };
  std::vector<double> goal_samples, all_samples;
  std::mt19937_64 rng(12345);
  std::uniform_int_distribution<std::size_t> pick(0, clusters.empty() ? 0 : clusters.size() - 1);
  for (int b = 0; b < kSamples && !clusters.empty(); ++b) {
    ConfusionMatrix sample;
    for (std::size_t k = 0; k < clusters.size(); ++k) sample.merge(clusters[pick(rng)]);
    goal_samples.push_back(sample.mean_iou(goal));
    all_samples.push_back(sample.mean_iou(all));
  }
  return {{"miou_goal", interval(goal, goal_samples)}, {"miou_all", interval(all, all_samples)},
          {"clusters", clusters.size()}};
}

nlohmann::json ConfusionMatrix::to_json() const {
  auto number = [](double v) { return std::isnan(v) ? nlohmann::json(nullptr) : nlohmann::json(v); };
  std::vector<int> goal(kGoalCategories.begin(), kGoalCategories.end()), all;
  nlohmann::json per_category = nlohmann::json::object();
  long long pixels = 0;
  for (int c = 1; c < kClasses; ++c) {
    all.push_back(c);
    per_category[std::string(category_info(static_cast<CategoryId>(c)).name)] = number(iou(c));
    pixels += truth_pixels(c);
  }
  return {{"miou_goal", number(mean_iou(goal))},
          {"miou_all", number(mean_iou(all))},
          {"per_category", per_category},
          {"pixel_accuracy", number(pixel_accuracy())},
          {"pixels", pixels}};
}

}  // namespace segnav::sim::task
