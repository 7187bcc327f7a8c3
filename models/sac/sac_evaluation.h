// Running a SAC policy (encoder + actor) over PointGoal episodes with continuous control: the
// frame stacks kept per environment, actions deterministic (tanh of the mean) unless asked, and
// the per-scene table of the embodiment paper's Table 2.
#pragma once

#include <nlohmann/json.hpp>

#include "models/sac/sac_networks.h"
#include "sims/env/evaluation.h"

namespace segnav::models::sac {

// A policy action in [-1, 1]^2 as the task's velocity command (m/s, deg/s).
std::array<float, 2> velocity_command(const float* action, const sim::task::TaskConfig& task);

// Where and how a policy is scored (Table 2, snapshot selection): `episodes_per_scene` PointGoal
// episodes on each of `scenes` from `seed`, deterministic actions, `envs` environments side by side.
struct SacEvaluationPlan {
  std::string scenes = "val:16";
  int episodes_per_scene = 20;
  std::uint64_t seed = 0;
  int envs = 8;
  int threads = 2;
  std::string device = "cpu";
};

// The evaluation episodes: `per_scene` PointGoal episodes on each scene of `scenes`.
std::vector<sim::task::Episode> sac_episodes(const SacConfig& config, const std::string& scenes, int per_scene,
                                             std::uint64_t seed, int threads);

sim::env::EvaluationResult evaluate_sac(SacPolicy& policy, const SacConfig& config,
                                        const std::vector<sim::task::Episode>& episodes, int envs, int threads,
                                        torch::Device device, bool deterministic = true,
                                        const sim::env::EvaluationHooks& hooks = {});

// Per scene (in the order first seen): episodes, SR, SPL, SoftSPL.
nlohmann::json per_scene_table(const std::vector<sim::task::EpisodeOutcome>& outcomes, float success_distance);

// SR and SPL over the outcomes, each as a mean with its 95 % interval (the cluster bootstrap over
// scenes, sims/task/intervals.h).
struct NavigationScores {
  nlohmann::json success, spl;
};
NavigationScores navigation_scores(const std::vector<sim::task::EpisodeOutcome>& outcomes, float success_distance);

// The policy a "sac-policy" checkpoint (segnav export sac) or a training checkpoint ("sac") holds,
// with its config.
struct LoadedSacPolicy {
  SacConfig config;
  SacPolicy policy{nullptr};
};
LoadedSacPolicy load_sac_policy(const std::string& path);
// Writes the acting part of a training checkpoint (encoder + actor, config, metrics).
void export_sac_policy(const std::string& training_checkpoint, const std::string& out);

}  // namespace segnav::models::sac
