// 95 % intervals for per-episode metrics by the cluster bootstrap: scenes are resampled with
// replacement, since the episodes of one scene are not independent. Deterministic (fixed seed), so
// a report prints the same interval twice.
#pragma once

#include <nlohmann/json.hpp>
#include <string>
#include <vector>

namespace segnav::sim::task {

// {"mean", "low", "high", "episodes"} of the values where `measured` is set, clustered by
// `scenes` (one per value); nulls when nothing is measured.
nlohmann::json bootstrap_mean(const std::vector<double>& values, const std::vector<char>& measured,
                              const std::vector<std::string>& scenes);

// The same with negative values taken as no measurement (an IoU where neither mask had a pixel).
nlohmann::json mean_with_interval(const std::vector<double>& values, const std::vector<std::string>& scenes);

// The difference of two means over different episodes, b − a, with its 95 % interval from
// resampling each side's scenes on its own (an agent on typical scenes against the same agent on
// atypical ones). Values < 0 are no measurement; nulls when either side has none.
nlohmann::json unpaired_difference(const std::vector<double>& a, const std::vector<std::string>& scenes_a,
                                   const std::vector<double>& b, const std::vector<std::string>& scenes_b);

// Two evaluations of the same episodes compared episode by episode. `a` and `b` are `segnav eval
// --json` outputs ("episodes": scene_id, episode_id, success, spl, soft_spl, goal_placement),
// matched by scene and episode id; with `placement` only the episodes whose goal stands so. Returns
// {"episodes", "goal_placement", "metrics": {success|spl|soft_spl: {"a", "b", "b_minus_a"}}}:
// the means over the matched episodes and b − a with its interval, clustered by scene. Throws
// segnav::Error naming what is missing: an "episodes" list, or any episode in common.
nlohmann::json paired_differences(const nlohmann::json& a, const nlohmann::json& b, const std::string& placement = "");

// One of those as a table cell, "0.600 [0.522, 0.684]" (with_sign: "+0.020 [-0.018, +0.058]");
// "—" when nothing was measured.
std::string interval_cell(const nlohmann::json& interval, bool with_sign = false);

}  // namespace segnav::sim::task
