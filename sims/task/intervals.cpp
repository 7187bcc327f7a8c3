#include "sims/task/intervals.h"

#include <algorithm>
#include <cstdio>
#include <map>
#include <random>
#include <utility>

#include "sims/core/check.h"

namespace segnav::sim::task {

namespace {
constexpr int kSamples = 2000;

// (sum, count) of the measured values per scene.
std::vector<std::pair<double, int>> scene_clusters(const std::vector<double>& values, const std::vector<char>& measured,
                                                   const std::vector<std::string>& scenes) {
  std::map<std::string, std::pair<double, int>> by_scene;
  for (std::size_t i = 0; i < values.size(); ++i) {
    if (!measured[i]) continue;
    auto& [s, c] = by_scene[scenes[i]];
    s += values[i];
    ++c;
  }
  std::vector<std::pair<double, int>> clusters;
  for (const auto& [scene, sc] : by_scene) clusters.push_back(sc);
  return clusters;
}

// One bootstrap mean: as many scenes as there are, drawn with replacement.
double resampled_mean(const std::vector<std::pair<double, int>>& clusters, std::mt19937_64& rng) {
  std::uniform_int_distribution<std::size_t> pick(0, clusters.size() - 1);
  double s = 0;
  int c = 0;
  for (std::size_t k = 0; k < clusters.size(); ++k) {
    const auto& cl = clusters[pick(rng)];
    s += cl.first;
    c += cl.second;
  }
  return c > 0 ? s / c : 0;
}

// Values < 0 are no measurement (an IoU where neither mask had a pixel).
std::vector<char> non_negative(const std::vector<double>& values) {
  std::vector<char> measured(values.size());
  for (std::size_t i = 0; i < values.size(); ++i) measured[i] = values[i] >= 0;
  return measured;
}

double mean_of(const std::vector<std::pair<double, int>>& clusters, int* count) {
  double s = 0;
  int c = 0;
  for (const auto& [sum, n] : clusters) {
    s += sum;
    c += n;
  }
  *count = c;
  return c > 0 ? s / c : 0;
}
}  // namespace

// Mean of the measured per-episode values and its 95 % interval from resampling scenes with
// replacement (the episodes of a scene are not independent).
nlohmann::json bootstrap_mean(const std::vector<double>& values, const std::vector<char>& measured,
                              const std::vector<std::string>& scenes) {
  const auto clusters = scene_clusters(values, measured, scenes);
  int n = 0;
  const double mean = mean_of(clusters, &n);
  if (n == 0) return {{"mean", nullptr}, {"low", nullptr}, {"high", nullptr}, {"episodes", 0}};
  std::mt19937_64 rng(12345);
  std::vector<double> means;
  for (int b = 0; b < kSamples; ++b) means.push_back(resampled_mean(clusters, rng));
  std::sort(means.begin(), means.end());
  return {{"mean", mean},
          {"low", means[static_cast<std::size_t>(0.025 * (kSamples - 1))]},
          {"high", means[static_cast<std::size_t>(0.975 * (kSamples - 1))]},
          {"episodes", n}};
}

nlohmann::json unpaired_difference(const std::vector<double>& a, const std::vector<std::string>& scenes_a,
                                   const std::vector<double>& b, const std::vector<std::string>& scenes_b) {
  SEGNAV_CHECK(a.size() == scenes_a.size() && b.size() == scenes_b.size(), "unpaired_difference: one scene per value");
  const auto ca = scene_clusters(a, non_negative(a), scenes_a), cb = scene_clusters(b, non_negative(b), scenes_b);
  int na = 0, nb = 0;
  const double ma = mean_of(ca, &na), mb = mean_of(cb, &nb);
  if (na == 0 || nb == 0) return {{"mean", nullptr}, {"low", nullptr}, {"high", nullptr}, {"episodes", 0}};
  std::mt19937_64 rng(12345);
  std::vector<double> d;
  for (int k = 0; k < kSamples; ++k) {
    const double ra = resampled_mean(ca, rng);
    d.push_back(resampled_mean(cb, rng) - ra);
  }
  std::sort(d.begin(), d.end());
  return {{"mean", mb - ma},
          {"low", d[static_cast<std::size_t>(0.025 * (kSamples - 1))]},
          {"high", d[static_cast<std::size_t>(0.975 * (kSamples - 1))]},
          {"episodes", na + nb}};
}

std::string interval_cell(const nlohmann::json& m, bool with_sign) {
  if (!m.is_object() || !m["mean"].is_number()) return "—";
  char s[96];
  std::snprintf(s, sizeof s, with_sign ? "%+.3f [%+.3f, %+.3f]" : "%.3f [%.3f, %.3f]", m["mean"].get<double>(),
                m["low"].get<double>(), m["high"].get<double>());
  return s;
}

nlohmann::json mean_with_interval(const std::vector<double>& values, const std::vector<std::string>& scenes) {
  return bootstrap_mean(values, non_negative(values), scenes);
}

nlohmann::json paired_differences(const nlohmann::json& a, const nlohmann::json& b, const std::string& placement) {
  auto episodes_of = [](const nlohmann::json& eval, const char* which) -> const nlohmann::json& {
    SEGNAV_CHECK(eval.is_object() && eval.contains("episodes") && eval["episodes"].is_array(),
                 std::string("evaluation ") + which + " has no \"episodes\" list (write it with segnav eval --json)");
    return eval["episodes"];
  };
  auto key = [](const nlohmann::json& e) {
    SEGNAV_CHECK(e.contains("scene_id") && e.contains("episode_id"), "an episode without scene_id or episode_id");
    return e["scene_id"].get<std::string>() + "/" + e["episode_id"].get<std::string>();
  };
  auto metric_of = [&](const nlohmann::json& e, const char* m) {
    SEGNAV_CHECK(e.contains(m) && (e[m].is_number() || e[m].is_boolean()), "episode " + key(e) + " has no number " + m);
    return e[m].is_boolean() ? (e[m].get<bool>() ? 1.0 : 0.0) : e[m].get<double>();
  };
  std::map<std::string, const nlohmann::json*> of_a;
  for (const auto& e : episodes_of(a, "A")) of_a[key(e)] = &e;
  std::vector<std::pair<const nlohmann::json*, const nlohmann::json*>> pairs;
  std::vector<std::string> scenes;
  for (const auto& e : episodes_of(b, "B")) {
    const auto it = of_a.find(key(e));
    if (it == of_a.end() || (!placement.empty() && e.value("goal_placement", std::string()) != placement)) continue;
    pairs.emplace_back(it->second, &e);
    scenes.push_back(e["scene_id"].get<std::string>());
  }
  SEGNAV_CHECK(!pairs.empty(), "the two evaluations have no episode in common" +
                                   (placement.empty() ? std::string() : " whose goal stands " + placement));
  nlohmann::json metrics = nlohmann::json::object();
  for (const char* m : {"success", "spl", "soft_spl"}) {
    std::vector<double> d;
    std::vector<char> measured;
    double sum_a = 0, sum_b = 0;
    for (const auto& [ea, eb] : pairs) {
      const double va = metric_of(*ea, m), vb = metric_of(*eb, m);
      sum_a += va;
      sum_b += vb;
      d.push_back(vb - va);
      measured.push_back(1);
    }
    const double n = static_cast<double>(pairs.size());
    metrics[m] = {{"a", sum_a / n}, {"b", sum_b / n}, {"b_minus_a", bootstrap_mean(d, measured, scenes)}};
  }
  return {{"episodes", pairs.size()}, {"goal_placement", placement}, {"metrics", metrics}};
}

}  // namespace segnav::sim::task
