// N independent environments (different scenes) stepped in parallel on a thread pool, with
// auto-reset, returning batched observations (observations.h): the sensors asked for, by name,
// and per-step rewards, dones and finished-episode outcomes.
#pragma once

#include <memory>
#include <vector>

#include "sims/core/thread_pool.h"
#include "sims/env/environment.h"
#include "sims/env/observations.h"
#include "sims/env/scene_library.h"

namespace segnav::sim::env {

struct VectorEnvConfig {
  task::TaskConfig task;
  std::vector<std::string> scene_ids;  // one per environment
  std::vector<std::string> sensors;    // by name (sensors.h); empty: default_sensors(task)
  SceneSearch scenes;                  // where scene ids are found and how files load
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
