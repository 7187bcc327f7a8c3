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
  SceneSearch scenes;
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

struct EvaluationHooks {
  std::function<void(const task::EpisodeOutcome&)> on_episode;  // after every finished episode
  std::function<bool(VectorEnv&)> on_step;  // after every vector step; false stops the evaluation
  std::function<void(VectorEnv&)> on_wave_start;  // a new wave of scenes has its first observations
};

EvaluationResult evaluate(const EvaluationConfig& config, const std::vector<task::Episode>& episodes,
                          Agent& agent, const EvaluationHooks& hooks = {});

// The same for continuous control (PointGoal with velocity actions): `act` maps the observations
// of `sensors` to one (linear m/s, angular deg/s) pair per environment.
using ContinuousPolicy = std::function<std::vector<std::array<float, 2>>(const ObservationBatch&)>;
EvaluationResult evaluate_continuous(const EvaluationConfig& config, const std::vector<task::Episode>& episodes,
                                     const std::vector<std::string>& sensors, const ContinuousPolicy& act,
                                     const EvaluationHooks& hooks = {});

// Episodes spread evenly over the scenes of a scene list (scene_library.h: a set train | val |
// test[:N], a scene file, a folder or a list file), generated in parallel. Scenes of a generated
// set that cannot host the task are skipped (and named in `skipped`); a scene file that cannot
// (no navigable area at the agent's height, no reachable goal category, no start in range) is
// refused with an error naming it and why.
struct DatasetRequest {
  std::string scenes = "val";
  int count = 100;
  std::uint64_t seed = 0;
  int threads = 2;
  // Object tasks: equal episodes per goal category (as SegDT's and Habitat's balanced splits),
  // drawn from a larger sample and spread over the scenes; a category the scenes cannot fill is
  // named in `skipped`.
  bool balanced = false;
  SceneSearch search;  // scene folder and load options for scene files (recorded in the file)
  // Object tasks: only episodes whose goal category stands so in its scene, "typical" or
  // "atypical" (procgen.h goal_placement: atypical-goal episodes, where the layout misleads);
  // empty: any.
  std::string goal_placement;
};
task::EpisodeDataset generate_dataset(const task::TaskConfig& task, const DatasetRequest& request,
                                      const std::function<void(int done, int total)>& progress = {},
                                      std::vector<std::string>* skipped = nullptr);

// Steps/s of the whole environment loop (render + step + observation batch + auto-reset).
// agent "random": uniform actions, so episodes mostly run to the step limit and resets are rare;
// "follower": the shortest-path follower (its planning timed apart), so episodes end at the goal
// after the task's real length and every reset's episode sampling is in the loop.
// The environments run on the first `envs` scenes of `scenes` (a scene set: train, train-house).
nlohmann::json bench_env(const task::TaskConfig& task, int envs, int steps, int threads,
                         const std::string& agent = "random", const std::string& scenes = "train");

}  // namespace segnav::sim::env
