// Navigation metrics per episode and aggregated (overall and per goal category):
// success, SPL, SoftSPL, DTS, path length, steps, collisions.
//
// SPL (Anderson et al. 2018): S * L / max(L, path length), L the shortest path to success.
// SoftSPL (Datta et al. 2020): SPL with S replaced by progress max(0, 1 - dT / d0).
// DTS (distance to success, Habitat ObjectNav): max(dT - success distance, 0).
#pragma once

#include <map>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

namespace segnav::sim::task {

struct EpisodeOutcome {
  std::string episode_id;
  std::string scene_id;
  std::string goal_category;   // empty for PointGoal
  bool success = false;
  float start_distance = 0;    // geodesic d0 to the goal, metres
  float final_distance = 0;    // geodesic dT, metres (infinity when unreachable)
  float path_length = 0;       // metres actually travelled
  int steps = 0;
  int collisions = 0;
  // The shortest path to success: for object goals the agent need only come within the success
  // distance, so this is d0 - success distance (Habitat measures ObjectNav SPL to the goal's view
  // points). Negative: use start_distance (PointGoal).
  float shortest_path_length = -1;
  // The goal cannot be reached from the start (start_distance infinite; a hand-written episode
  // may hold one): a failure with SPL and SoftSPL 0, left out of the DTS mean.
  bool unreachable = false;
  // "atypical" when no instance of the goal category stands in the room kind the generator puts
  // it in, "typical" when one does, empty when that cannot be said (procgen.h goal_placement).
  std::string goal_placement;
};

struct EpisodeMetrics {
  float success = 0, spl = 0, soft_spl = 0, dts = 0;
  float path_length = 0, steps = 0, collisions = 0;
};

// What is left to walk before a stop at `distance` succeeds (0 inside the success radius): DTS,
// the object tasks' shortest path to success and their progress reward.
inline float distance_to_success_region(float distance, float success_distance) {
  return distance > success_distance ? distance - success_distance : 0.f;
}

EpisodeMetrics compute_metrics(const EpisodeOutcome& outcome, float success_distance);

// Means over episodes, overall and per goal category; never NaN (an unreachable episode's DTS is
// not counted, and a set of only unreachable episodes has DTS 0).
struct MetricsSummary {
  int episodes = 0;
  int unreachable = 0;  // episodes whose goal cannot be reached (DTS is the mean over the others)
  EpisodeMetrics mean;
  std::map<std::string, std::pair<int, EpisodeMetrics>> per_category;
  std::map<std::string, std::pair<int, EpisodeMetrics>> per_placement;  // episodes with a goal placement
};

MetricsSummary summarise(const std::vector<EpisodeOutcome>& outcomes, float success_distance);

nlohmann::json to_json(const EpisodeMetrics& metrics);
nlohmann::json to_json(const EpisodeOutcome& outcome, const EpisodeMetrics& metrics);
nlohmann::json to_json(const MetricsSummary& summary);

}  // namespace segnav::sim::task
