// Recording teacher trajectories for SegDT's behaviour cloning (`segnav dataset trajectories`):
// ObjectGoal episodes generated on a scene set, run by a teacher — the GoalReacher RNN acting on
// ground-truth goal masks, or the shortest-path follower — with every step's observation, action,
// the teacher's action distribution and value. The follower has no distribution or value: its
// action is one-hot and its value the discounted return of the rewards it then received.
// Torch-free interface.
#pragma once

#include <cstdint>
#include <functional>
#include <string>
#include <vector>

#include "sims/dataset/trajectory_data.h"
#include "sims/env/environment.h"
#include "sims/env/observations.h"

namespace segnav::models::segdt {

struct RecordRequest {
  std::string teacher = "goalreacher";  // goalreacher | spf
  std::string teacher_checkpoint = "models/checkpoints/goalreacher.pt";
  std::string scenes = "train:200";
  // An ObjectGoal task config JSON (empty: TaskConfig's ObjectGoal defaults); the houses' is
  // models/configs/task_objectgoal_house.json (view points that see their object). The frame
  // size and RGB come from this request.
  std::string task_config;
  int episodes = 2000;
  std::uint64_t seed = 0;
  int width = 64, height = 64;
  int num_actions = 4;       // the follower's action space (the GoalReacher's is its own)
  bool sample = false;       // the GoalReacher samples its actions instead of taking the most likely
  float gamma = 0.99f;       // the follower's value targets
  int envs = 8;
  int threads = 2;
  std::string device = "cpu";
};

// Episodes in the order of their scene and id; the same request gives the same trajectories at
// any thread count. progress(episodes done, total).
std::vector<sim::dataset::Trajectory> record_trajectories(const RecordRequest& request,
                                                          const std::function<void(int, int)>& progress = {});

// Appends environment e's step of `obs` (its RGB, depth, semantics and previous action) to `t`,
// with the action taken and the teacher's distribution and value; an empty `t` first takes the
// episode's ids, goal and frame size from `env`. Reward 0 (booked when the step's result is known).
void record_step(sim::dataset::Trajectory& t, const sim::env::Environment& env, const sim::env::ObservationBatch& obs,
                 int e, int action, const float* probs, float value, int num_actions);

}  // namespace segnav::models::segdt
