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

namespace segnav::models::segdt {

struct RecordRequest {
  std::string teacher = "goalreacher";  // goalreacher | spf
  std::string teacher_checkpoint = "models/checkpoints/goalreacher.pt";
  std::string scenes = "train:200";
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

}  // namespace segnav::models::segdt
