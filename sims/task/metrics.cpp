#include "sims/task/metrics.h"

#include <algorithm>
#include <cmath>
#include <limits>

namespace segnav::sim::task {
namespace {

void accumulate(EpisodeMetrics& sum, const EpisodeMetrics& m) {
  sum.success += m.success;
  sum.spl += m.spl;
  sum.soft_spl += m.soft_spl;
  if (std::isfinite(m.dts)) sum.dts += m.dts;
  sum.path_length += m.path_length;
  sum.steps += m.steps;
  sum.collisions += m.collisions;
}

// Means of a sum over n episodes, dts_n of them with a finite DTS.
EpisodeMetrics divided(EpisodeMetrics m, int n, int dts_n) {
  if (n == 0) return m;
  const float k = 1.f / static_cast<float>(n);
  const float dts = dts_n > 0 ? m.dts / static_cast<float>(dts_n) : 0.f;
  return {m.success * k, m.spl * k, m.soft_spl * k, dts, m.path_length * k, m.steps * k, m.collisions * k};
}

}  // namespace

EpisodeMetrics compute_metrics(const EpisodeOutcome& o, float success_distance) {
  EpisodeMetrics m;
  if (o.unreachable || !std::isfinite(o.start_distance)) {
    m.dts = std::numeric_limits<float>::infinity();  // left out of the means
    m.path_length = o.path_length;
    m.steps = static_cast<float>(o.steps);
    m.collisions = static_cast<float>(o.collisions);
    return m;
  }
  const float d0 = o.start_distance;
  const float shortest = o.shortest_path_length >= 0 ? o.shortest_path_length : d0;
  const float efficiency =
      shortest > 0 ? shortest / std::max(shortest, o.path_length) : (o.path_length > 0 ? 0.f : 1.f);
  const float progress = std::isfinite(o.final_distance) && d0 > 0
                             ? std::max(0.f, 1.f - o.final_distance / d0)
                             : (o.success ? 1.f : 0.f);
  m.success = o.success ? 1.f : 0.f;
  m.spl = m.success * efficiency;
  m.soft_spl = (o.success ? 1.f : progress) * efficiency;
  m.dts = std::isfinite(o.final_distance) ? distance_to_success_region(o.final_distance, success_distance) : d0;
  m.path_length = o.path_length;
  m.steps = static_cast<float>(o.steps);
  m.collisions = static_cast<float>(o.collisions);
  return m;
}

MetricsSummary summarise(const std::vector<EpisodeOutcome>& outcomes, float success_distance) {
  MetricsSummary s;
  s.episodes = static_cast<int>(outcomes.size());
  int finite_dts = 0;
  std::map<std::string, int> category_finite_dts, placement_finite_dts;
  auto add_to = [](std::map<std::string, std::pair<int, EpisodeMetrics>>& groups, std::map<std::string, int>& finite_of,
                   const std::string& key, const EpisodeMetrics& m) {
    finite_of[key] += std::isfinite(m.dts);
    auto& [count, sum] = groups[key];
    ++count;
    accumulate(sum, m);
  };
  for (const auto& o : outcomes) {
    const auto m = compute_metrics(o, success_distance);
    const bool finite = std::isfinite(m.dts);
    s.unreachable += !finite;
    finite_dts += finite;
    accumulate(s.mean, m);
    add_to(s.per_category, category_finite_dts, o.goal_category, m);
    if (!o.goal_placement.empty()) add_to(s.per_placement, placement_finite_dts, o.goal_placement, m);
  }
  s.mean = divided(s.mean, s.episodes, finite_dts);
  for (auto& [name, entry] : s.per_category)
    entry.second = divided(entry.second, entry.first, category_finite_dts[name]);
  for (auto& [name, entry] : s.per_placement)
    entry.second = divided(entry.second, entry.first, placement_finite_dts[name]);
  return s;
}

nlohmann::json to_json(const EpisodeMetrics& m) {
  return {{"success", m.success}, {"spl", m.spl},       {"soft_spl", m.soft_spl},
          {"dts", m.dts},         {"path_length", m.path_length},
          {"steps", m.steps},     {"collisions", m.collisions}};
}

nlohmann::json to_json(const EpisodeOutcome& o, const EpisodeMetrics& m) {
  auto j = to_json(m);
  if (!std::isfinite(m.dts)) j["dts"] = nullptr;
  if (o.unreachable || !std::isfinite(o.start_distance)) j["unreachable"] = true;
  j["episode_id"] = o.episode_id;
  j["scene_id"] = o.scene_id;
  j["goal_category"] = o.goal_category;
  if (!o.goal_placement.empty()) j["goal_placement"] = o.goal_placement;
  j["start_distance"] = std::isfinite(o.start_distance) ? nlohmann::json(o.start_distance) : nlohmann::json(nullptr);
  j["final_distance"] = std::isfinite(o.final_distance) ? nlohmann::json(o.final_distance) : nlohmann::json(nullptr);
  return j;
}

nlohmann::json to_json(const MetricsSummary& s) {
  auto groups = [](const std::map<std::string, std::pair<int, EpisodeMetrics>>& of) {
    nlohmann::json per = nlohmann::json::object();
    for (const auto& [name, entry] : of) {
      auto j = to_json(entry.second);
      j["episodes"] = entry.first;
      per[name.empty() ? "none" : name] = j;
    }
    return per;
  };
  auto overall = to_json(s.mean);
  overall["episodes"] = s.episodes;
  overall["unreachable"] = s.unreachable;
  nlohmann::json j{{"overall", overall}, {"per_category", groups(s.per_category)}};
  if (!s.per_placement.empty()) j["per_goal_placement"] = groups(s.per_placement);
  return j;
}

}  // namespace segnav::sim::task
