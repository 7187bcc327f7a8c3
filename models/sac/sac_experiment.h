// `segnav experiment embodiment --part navigation`: the embodiment paper's Table 2 in our world.
// A SAC policy runs deterministically on `episodes_per_scene` PointGoal episodes on each of
// `scenes` (val:16 x 20 by default, as the paper's 16 scenes x 20 episodes); the result is the
// per-scene SPL table beside the paper's numbers, SR and SPL with 95 % intervals (the cluster
// bootstrap over scenes), as JSON and as Markdown (docs/results/embodiment.md). Policies in
// `compare` run on the same episodes, and a second table gives one row per policy with what it
// reads (privileged inputs named) and its difference from the first, paired by episode.
#pragma once

#include <nlohmann/json.hpp>
#include <string>

#include "models/core/result_tables.h"
#include "models/sac/sac_evaluation.h"

namespace segnav::models::sac {

struct EmbodimentNavigationRequest : SacEvaluationPlan {
  std::string checkpoint;
  std::vector<std::string> compare;  // further policies on the same episodes
};

struct EmbodimentNavigationResult {
  nlohmann::json json;
  std::string markdown;
  std::vector<ResultTable> tables;  // the Markdown's tables as data
};

EmbodimentNavigationResult run_embodiment_navigation(const EmbodimentNavigationRequest& request);
void write_embodiment_into_readme(const std::string& path, const std::string& markdown);

}  // namespace segnav::models::sac
