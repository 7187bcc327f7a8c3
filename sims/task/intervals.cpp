#include "sims/task/intervals.h"

#include <algorithm>
#include <cstdio>
#include <map>
#include <random>
#include <utility>

namespace segnav::sim::task {

namespace {
constexpr int kSamples = 2000;
}  // namespace

// Mean of the measured per-episode values and its 95 % interval from resampling scenes with
// replacement (the episodes of a scene are not independent).
nlohmann::json bootstrap_mean(const std::vector<double>& values, const std::vector<char>& measured,
                              const std::vector<std::string>& scenes) {
  std::map<std::string, std::pair<double, int>> by_scene;
  double sum = 0;
  int n = 0;
  for (std::size_t i = 0; i < values.size(); ++i) {
    if (!measured[i]) continue;
    auto& [s, c] = by_scene[scenes[i]];
    s += values[i];
    ++c;
    sum += values[i];
    ++n;
  }
  if (n == 0) return {{"mean", nullptr}, {"low", nullptr}, {"high", nullptr}, {"episodes", 0}};
  std::vector<std::pair<double, int>> clusters;
  for (const auto& [scene, sc] : by_scene) clusters.push_back(sc);
  std::mt19937_64 rng(12345);
  std::uniform_int_distribution<std::size_t> pick(0, clusters.size() - 1);
  std::vector<double> means;
  for (int b = 0; b < kSamples; ++b) {
    double s = 0;
    int c = 0;
    for (std::size_t k = 0; k < clusters.size(); ++k) {
      const auto& cl = clusters[pick(rng)];
      s += cl.first;
      c += cl.second;
    }
    means.push_back(c > 0 ? s / c : 0);
  }
  std::sort(means.begin(), means.end());
  return {{"mean", sum / n},
          {"low", means[static_cast<std::size_t>(0.025 * (kSamples - 1))]},
          {"high", means[static_cast<std::size_t>(0.975 * (kSamples - 1))]},
          {"episodes", n}};
}

// Values < 0 are no measurement (an IoU where neither mask had a pixel).
std::string interval_cell(const nlohmann::json& m, bool with_sign) {
  if (!m.is_object() || !m["mean"].is_number()) return "—";
  char s[96];
  std::snprintf(s, sizeof s, with_sign ? "%+.3f [%+.3f, %+.3f]" : "%.3f [%.3f, %.3f]", m["mean"].get<double>(),
                m["low"].get<double>(), m["high"].get<double>());
  return s;
}

nlohmann::json mean_with_interval(const std::vector<double>& values, const std::vector<std::string>& scenes) {
  std::vector<char> measured(values.size());
  for (std::size_t i = 0; i < values.size(); ++i) measured[i] = values[i] >= 0;
  return bootstrap_mean(values, measured, scenes);
}

}  // namespace segnav::sim::task
