// Training GoalReacher: DAgger-style behaviour cloning from the shortest-path follower (the
// learner acts, the follower labels), then PPO fine-tuning, on a vectorised environment over the
// training scenes, data-parallel over ranks (DD-PPO) when world_size > 1. Checkpoints, resume and
// the progress/metrics hooks the command line and the dashboard use. Torch-free interface.
#pragma once

#include <functional>
#include <memory>
#include <set>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "models/policy/goalreacher_config.h"
#include "models/rl/distributed_config.h"
#include "sims/env/agents.h"
#include "sims/task/metrics.h"

namespace segnav::models::rl {

// Where and how one run trains, whatever the model.
struct TrainRun {
  std::string out_dir;         // checkpoints (latest.pt, best.pt, final.pt); empty: none written
  std::string resume;          // checkpoint to continue from
  std::string device = "cpu";
  DistributedConfig distributed;
  long long max_updates = -1;  // stop after this many updates of this run (bench, tests)
};

struct TrainOptions : TrainRun {
  policy::GoalReacherConfig config;
  bool config_given = true;    // false with resume: continue with the checkpoint's config
};

// The config a run continues with: the checkpoint's (`resume`, model name `model`) when none was
// given, else the given one, which must have the checkpoint's "model" section. Throws
// segnav::Error naming the checkpoint otherwise.
nlohmann::json checkpoint_config(const std::string& resume, const std::string& model, const nlohmann::json& given,
                                 bool config_given);

// Seconds spent per phase of the loop, summed over this run (this rank). With train.overlap the
// actor's phases (env, policy, teacher, wait_params) and the learner's (learn, allreduce,
// wait_rollout) run side by side, so their fractions of the wall time add up to about 2.
struct PhaseSeconds {
  double env = 0;           // VectorEnv.step: simulation + render + observation batch
  double policy = 0;        // tensors from observations and the acting forward pass
  double teacher = 0;       // the teacher's labels (DAgger updates only)
  double learn = 0;         // updates, less the all-reduce
  double allreduce = 0;     // Gloo collectives
  double wait_rollout = 0;  // overlap: the learner idle, waiting for the actor's next rollout
  double wait_params = 0;   // overlap: the actor idle, waiting for the parameters it acts with
  PhaseSeconds& operator+=(const PhaseSeconds& o);
  nlohmann::json to_json() const;
};

struct TrainProgress {
  long long step = 0, total_steps = 0;  // environment steps, all ranks
  long long updates = 0;
  std::string phase;  // "dagger" | "ppo"
  double beta = 0;    // DAgger: probability that the follower acts
  double steps_per_s = 0, eta_s = 0, elapsed_s = 0;
  // Rolling over the last metrics_window episodes (this rank; only learner-driven ones count).
  double reward = 0, success = 0, spl = 0;
  int episodes = 0;
  double total_loss = 0, policy_loss = 0, value_loss = 0, entropy = 0, accuracy = 0, clip_fraction = 0;
  double learning_rate = 0;
  PhaseSeconds phases;
  nlohmann::json to_json() const;
};

struct TrainHooks {
  std::function<void(const TrainProgress&)> on_update;  // rank 0, after every update
  std::function<void(const sim::task::EpisodeOutcome&, double episode_return)> on_episode;  // rank 0
  std::function<bool(sim::env::VectorEnv&)> on_step;  // rank 0, after every vector step; false stops
  // every rank, after every vector step: true stops (SIGTERM under srun reaches every rank); the
  // ranks agree on the update they stop after, and rank 0 saves latest.pt
  std::function<bool()> stop_requested;
  // rank 0, after every checkpoint write (latest.pt, best.pt), with the progress it records
  std::function<void(const std::string& path, const TrainProgress&)> on_checkpoint;
};

struct TrainResult {
  long long step = 0, updates = 0;
  double seconds = 0;
  std::string checkpoint;  // the last one written (empty when out_dir is empty)
  TrainProgress last;
};

TrainResult train_goalreacher(const TrainOptions& options, const TrainHooks& hooks = {});

// The whole loop (collect + learn) for `updates` updates after one warm-up, for each world size
// (ranks as threads in this process, Gloo over loopback), with the per-phase split and the mean
// episode length (which sets how often environments reset). `init`: a GoalReacher checkpoint to
// start from (empty: a fresh network, whose episodes are a few steps long).
nlohmann::json bench_train(const policy::GoalReacherConfig& config, const std::vector<int>& world_sizes, int updates,
                           int threads, const std::string& algo, const std::string& init = "");

// A VectorEnv of `count` environments on scenes[offset], scenes[offset + 1], ... (wrapping), with
// config's task, seed and threads. A scene that cannot host the task is left out and added to
// `unusable`; the error names `scene_set` when none is left.
std::unique_ptr<sim::env::VectorEnv> make_training_envs(sim::env::VectorEnvConfig config,
                                                       const std::vector<std::string>& scenes, long long offset,
                                                       int count, std::set<std::string>& unusable,
                                                       const std::string& scene_set);

// An evaluator agent from a GoalReacher checkpoint; stop_confidence: see policy::pick_actions.
std::unique_ptr<sim::env::Agent> load_goalreacher_agent(const std::string& checkpoint, const std::string& device,
                                                        bool sample = false, float stop_confidence = 0.f);

}  // namespace segnav::models::rl
