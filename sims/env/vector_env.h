// N independent environments (different scenes) stepped in parallel on a thread pool, with
// auto-reset, returning batched observations in contiguous arrays (env-major), ready to become
// tensors: RGB, depth, semantic categories, the binary goal mask, goal category, GPS+compass,
// the point goal, the previous action, and per-step rewards, dones and finished-episode outcomes.
#pragma once

#include <memory>
#include <vector>

#include "sims/core/thread_pool.h"
#include "sims/env/environment.h"

namespace segnav::sim::env {

struct ObservationBatch {
  int envs = 0, height = 0, width = 0;
  std::vector<std::uint8_t> rgb;       // envs x H x W x 3 (empty when the task has rgb off)
  std::vector<float> depth;            // envs x H x W, metres
  std::vector<std::uint8_t> semantic;  // envs x H x W, mpcat40 ids
  std::vector<std::uint8_t> goal_mask; // envs x H x W, 1 = goal category
  std::vector<std::int32_t> goal_category;  // envs; -1 for PointGoal
  std::vector<float> gps_compass;      // envs x 3
  std::vector<float> point_goal;       // envs x 2 (distance, angle)
  std::vector<std::int32_t> previous_action;  // envs; -1 at an episode start
  std::vector<float> reward;           // envs: reward of the last step
  std::vector<std::uint8_t> done;      // envs: the last step ended an episode
  std::vector<std::optional<task::EpisodeOutcome>> outcome;  // envs: the finished episode
};

struct VectorEnvConfig {
  task::TaskConfig task;
  std::vector<std::string> scene_ids;  // one per environment
  std::string scene_dir;
  std::uint64_t seed = 0;              // environment i uses seed + i
  int threads = 2;
};

class VectorEnv {
 public:
  // Loads the scenes (in parallel) and starts every environment's first episode.
  // `episodes_per_env`, when given, replays those episodes (one list per environment).
  explicit VectorEnv(const VectorEnvConfig& config,
                     std::vector<std::vector<task::Episode>> episodes_per_env = {});

  int size() const { return static_cast<int>(envs_.size()); }
  Environment& env(int i) { return *envs_[static_cast<std::size_t>(i)]; }
  const ObservationBatch& observations() const { return batch_; }

  // One action per environment (idle environments ignore theirs). Fills observations().
  const ObservationBatch& step(const std::vector<nav::Action>& actions);
  const ObservationBatch& step_continuous(const std::vector<std::array<float, 2>>& actions);
  bool all_idle() const;

 private:
  void gather(int i);

  ThreadPool pool_;
  std::vector<std::unique_ptr<Environment>> envs_;
  ObservationBatch batch_;
};

}  // namespace segnav::sim::env
