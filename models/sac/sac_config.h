// The SAC PointGoal configuration (the embodiment paper, Sec. 3): the encoder's and heads' sizes,
// SAC's constants, the replay buffer's bounds, the distributed run (rollout workers, evaluation
// agents, the learner's schedule) and the task, as plain data with every default here. JSON in
// and out; an unknown key, a wrong type or a value out of range is an error naming the field.
// Torch-free.
#pragma once

#include <nlohmann/json.hpp>
#include <string>

#include "sims/task/task_config.h"

namespace segnav::models::sac {

struct SacModelConfig {
  int frame_stack = 4;         // the paper: a stack of 4 RGB frames and of the sensor vector
  int base_channels = 16;      // the 9-layer ResNet's stages: c, 2c, 4c, 8c
  int groups = 8;              // GroupNorm groups (fewer where a stage has fewer channels)
  int temporal_channels = 64;  // the 3-layer Conv1D over the stack
  int sensor_hidden = 64;      // the 2-layer sensor MLP
  int fusion_dim = 256;        // the 2-layer fusion MLP: the encoder's output
  int head_hidden = 256;       // actor and critic MLPs
  float log_std_min = -5.f, log_std_max = 2.f;  // the actor's log standard deviation range (SAC-AE's)

  void validate() const;
};

struct SacAlgoConfig {
  float gamma = 0.99f;         // SAC (Haarnoja et al. 2018)
  float tau = 0.005f;          // Polyak rate of the target critic and target encoder
  float actor_lr = 1e-4f;      // the embodiment paper: learning rate 1e-4
  float critic_lr = 1e-4f;
  float alpha_lr = 1e-4f;
  float initial_alpha = 0.1f;
  // The temperature's target entropy; 0 means -|A| (SAC's rule: -2 for (v, omega)).
  float target_entropy = 0.f;
  int batch_size = 64;
  int replay_capacity = 100000;   // transitions
  int replay_memory_mb = 2048;    // the buffer never takes more (frames are stored once, as uint8)
  int learning_starts = 2000;     // transitions in the buffer before the first update
  int actor_every = 1;            // actor and temperature update every this many critic updates
  int target_every = 1;           // Polyak update every this many critic updates
  // DrQ (Kostrikov et al. 2020): the learner's frames are shifted by up to this many pixels each
  // way (edge pixels repeated, one shift per sampled window); 0: no augmentation. DrQ: 4 at 84 px.
  int augment_shift = 0;

  float resolved_target_entropy() const { return target_entropy != 0.f ? target_entropy : -2.f; }
  void validate() const;
};

struct SacTrainConfig {
  int workers = 1;               // rollout worker processes started by the learner (--workers)
  int evaluators = 1;            // evaluation agents started by the learner
  int envs_per_worker = 4;
  int chunk_steps = 8;           // steps per environment in one transition message
  std::string scenes = "train";  // the workers' scenes; worker k starts at scene k x envs_per_worker
  int scene_rotation_steps = 2000;  // a worker moves its environments to new scenes after this many steps
  std::string eval_scenes = "val:16";
  int eval_episodes_per_scene = 20;
  long long updates = 20000;     // the learner stops after this many updates
  long long max_env_steps = 0;   // ... or once workers have delivered this many transitions (0: no limit)
  int push_every = 20;           // parameters go to workers and evaluators every this many updates
  int log_every = 50;            // a progress line / metrics row every this many updates
  int checkpoint_every = 1000;   // updates
  // Updates between kept snapshots, snapshots/update_<N>.pt beside latest.pt (0: none): the
  // candidates `segnav export sac --select` scores on val.
  int snapshot_every = 0;
  int worker_threads = 1;        // torch threads of each worker and evaluator
  // Steps per second each worker and evaluator runs at most (0: as fast as it can). On a machine
  // where clients and learner share a few cores the learner's updates are the scarce resource:
  // a cap keeps the replay ratio (sampled / delivered transitions) up.
  double client_steps_per_s = 0;
  std::uint64_t seed = 0;
  double timeout_s = 60;         // a link that delivers nothing for this long counts as dead

  void validate() const;
};

struct SacConfig {
  SacModelConfig model;
  SacAlgoConfig sac;
  SacTrainConfig train;
  sim::task::TaskConfig task = default_task();

  static sim::task::TaskConfig default_task();  // PointGoal, continuous (v, omega), RGB 64 x 64
  // Floats of one step's sensor vector: velocity (2), the goal in the agent frame (2), the
  // waypoints (2 x task.waypoints).
  int sensor_size() const { return 4 + 2 * task.waypoints; }
  void validate() const;
  nlohmann::json to_json() const;
  static SacConfig from_json(const nlohmann::json& json);  // throws segnav::Error
  static SacConfig load(const std::string& path);          // names the file in errors
  static nlohmann::json schema();                          // the form schema (job kinds)
};

}  // namespace segnav::models::sac
