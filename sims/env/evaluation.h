// Running an agent over an episode set: episodes grouped by scene, scenes run side by side in a
// vectorised environment (waves of `envs` scenes), outcomes collected and summarised.
#pragma once

#include <functional>
#include <nlohmann/json.hpp>

#include "sims/env/agents.h"
#include "sims/env/vector_env.h"

namespace segnav::sim::env {

struct EvaluationConfig {
  task::TaskConfig task;
  std::string scene_dir;
  int envs = 8;
  int threads = 2;
  std::uint64_t seed = 0;
};

struct EvaluationResult {
  std::vector<task::EpisodeOutcome> outcomes;
  task::MetricsSummary summary;
  double seconds = 0;
  long long steps = 0;
  nlohmann::json to_json(float success_distance) const;
};

// `on_episode` (optional) is called after every finished episode.
EvaluationResult evaluate(const EvaluationConfig& config, const std::vector<task::Episode>& episodes,
                          Agent& agent,
                          const std::function<void(const task::EpisodeOutcome&)>& on_episode = {});

// Steps/s of the whole environment loop (render + step + observation batch) with a random agent.
nlohmann::json bench_env(const task::TaskConfig& task, int envs, int steps, int threads);

}  // namespace segnav::sim::env
