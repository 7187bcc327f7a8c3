// The GoalReacher configuration: network sizes and the training schedule (behaviour cloning with
// DAgger from the shortest-path follower, then PPO), as plain data with every default in this one
// header. JSON in and out; an unknown key or a wrong type is an error naming the field.
// Torch-free, so that the command line and the job kinds can read configs without libtorch headers.
#pragma once

#include <cstdint>
#include <nlohmann/json.hpp>
#include <string>

#include "sims/core/fields.h"
#include "sims/task/task_config.h"

namespace segnav::models::policy {

struct GoalReacherModelConfig {
  int resolution = 32;         // the encoder's input side; larger observations are area-downsampled
  bool use_rgb = false;        // depth + goal mask only by default (SkillFusion's GoalReacher sees both)
  int base_channels = 16;      // ResNet stages: c, 2c, 4c at 1/2, 1/4, 1/8 of the input
  int compress_channels = 16;  // 1x1 conv before the flatten
  int visual_dim = 256;        // encoder output
  int hidden_size = 256;       // GRU; SkillFusion uses 512 (models/configs/goalreacher_large.json)
  int category_embedding = 32;
  int action_embedding = 16;
  // 4 = stop, forward, turn_left, turn_right: the follower never looks up or down and the goal is
  // in view at the start (SegDT goal reaching), so look up/down only slows learning. 6 = all.
  int num_actions = 4;
  bool mask_features = true;   // goal-mask area, centroid and depth statistics fed to the GRU
  float max_depth = 10.f;      // depth normalisation (the task camera's far plane)

  void validate() const;
};

struct PpoConfig {
  // SegDT / DD-PPO defaults: γ 0.99, GAE τ 0.95, clip 0.2, value 0.5, entropy 0.01.
  float gamma = 0.99f;
  float tau = 0.95f;
  float clip = 0.2f;
  float value_coef = 0.5f;
  float entropy_coef = 0.01f;
  float lr = 2.5e-4f;
  float max_grad_norm = 0.5f;
  int epochs = 2;
  int minibatches = 2;  // per epoch, each a set of whole environment sequences
};

struct TrainScheduleConfig {
  int envs = 16;
  int rollout_steps = 64;            // T
  std::string scenes = "train";      // scene set the environments draw from
  int scene_rotation = 8;            // updates between swapping in the next scenes of the set
  std::uint64_t seed = 0;
  int threads = 2;                   // environment threads (torch threads come from --threads)
  // Collect the next rollout on a thread of its own while the learner updates on the last one (the
  // actor acts with the parameters one update old, as in BPS and VER; PPO's ratio is taken to the
  // policy that acted). The actor's forward passes run on one torch thread: at 16 frames a batch
  // they are faster so on this 2-core machine. false: collect, then learn, in turn.
  bool overlap = true;
  // The teacher that labels every step (and acts with probability beta): "follower", the
  // shortest-path follower, or "explorer", the exploring oracle (it heads for the most open part
  // of its view until the goal has been in sight, then follows the shortest path: ObjectNav, where
  // the goal is not in sight at the start), or "layout_explorer", the layout-guided exploring
  // oracle (sim::env::CueExplorer: it heads for the objects the layout prior ties to the goal
  // first; only a model family that has a layout prior can use it, L-sTDE's), or
  // "frontier_explorer", the frontier-based exploring oracle (sim::env::FrontierExplorer: it walks
  // to the nearest edge of what it has seen until the goal has been in view; made for houses,
  // where the depth-band explorer succeeds in 0.20 of train-house ObjectNav episodes and this one
  // in 0.83; it stops as spf-view does and ignores teacher_stop_distance).
  std::string teacher = "follower";
  // The exploring oracle's stopping distance in metres (Environment::exploring_oracle_action):
  // above 0 and below the task's success distance, it walks on into the success region and stops
  // that close to the goal; otherwise it stops as soon as stopping succeeds.
  float teacher_stop_distance = -1.f;
  // Phase 1: DAgger from the shortest-path follower (the learner acts with probability 1 - β,
  // the follower labels every step); β decays linearly to 0 over dagger_beta_steps.
  long long dagger_steps = 600000;
  float dagger_beta_start = 1.0f;
  long long dagger_beta_steps = 100000;
  float bc_lr = 1e-3f;
  // Negative: bc_lr throughout. Otherwise the rate falls linearly from bc_lr at step
  // bc_lr_decay_start to bc_lr_end at dagger_steps (a function of the global step, so a resumed
  // run continues the same schedule).
  float bc_lr_end = -1.f;
  long long bc_lr_decay_start = 0;
  int bc_epochs = 2;
  int bc_minibatches = 2;
  float bc_value_coef = 0.5f;        // the critic learns returns during cloning, ready for PPO
  // Phase 2: PPO fine-tuning.
  long long ppo_steps = 0;
  PpoConfig ppo;
  int checkpoint_every = 10;         // updates
  int metrics_window = 200;          // episodes in the rolling SR/SPL

  long long total_steps() const { return dagger_steps + ppo_steps; }
  double bc_learning_rate(long long step) const;  // the cloning schedule at a global step
  void validate() const;                          // throws segnav::Error naming the field
};

// The schedule's fields, for other model families' configs (FieldTable section).
const FieldTable<TrainScheduleConfig>& train_schedule_fields();
// A config's "task" section: TaskConfig::from_json with `default_kind` when it names no task;
// errors are prefixed with `where`.
sim::task::TaskConfig read_task_section(const nlohmann::json& j, const std::string& where, const char* default_kind);

struct GoalReacherConfig {
  GoalReacherModelConfig model;
  TrainScheduleConfig train;
  sim::task::TaskConfig task = sim::task::TaskConfig::objectgoal();

  long long total_steps() const { return train.total_steps(); }
  double bc_learning_rate(long long step) const { return train.bc_learning_rate(step); }
  void validate() const;
  nlohmann::json to_json() const;
  static GoalReacherConfig from_json(const nlohmann::json& json);  // throws segnav::Error
  static GoalReacherConfig load(const std::string& path);          // names the file in errors
};

}  // namespace segnav::models::policy
