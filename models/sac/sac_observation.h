// What SAC sees of a PointGoal environment: the sensors it names, one step's sensor vector
// (velocity, the goal in the agent frame, the shortest-path waypoints), and the per-environment
// stacks of the last F frames and vectors (an episode's first step repeated before its start).
#pragma once

#include <torch/torch.h>

#include <string>
#include <vector>

#include "models/sac/sac_config.h"
#include "sims/env/observations.h"

namespace segnav::models::sac {

// rgb, velocity, point_goal, and waypoints unless the task reads none (task.waypoints 0: the
// policy sees RGB, velocity and the point goal only, nothing privileged).
std::vector<std::string> sac_sensors(const sim::task::TaskConfig& task);
// The privileged inputs among them, as a result row names them: {"10 waypoints"}, or none.
std::vector<std::string> privileged_inputs(const sim::task::TaskConfig& task);

// Environment i's step vector (config.sensor_size() floats) into `out`: velocity (m/s, rad/s),
// the goal as (forward, left) metres, the waypoints (if any) as (forward, left) pairs.
void sensor_vector(const sim::env::ObservationBatch& obs, int i, float* out);

class FrameStacker {
 public:
  FrameStacker(int envs, int frame_stack, int height, int width, int sensor_size);
  // Takes each environment's current frame and vector; an episode start refills its stack.
  void push(const sim::env::ObservationBatch& obs);
  torch::Tensor frames() const;   // [E, F, H, W, 3] uint8 (a copy)
  torch::Tensor sensors() const;  // [E, F * S] float (a copy)
  // Environment i's newest frame and vector (what the replay stores for this step).
  const std::uint8_t* newest_frame(int i) const;
  const float* newest_sensors(int i) const;

 private:
  int envs_, stack_, sensor_size_;
  std::size_t frame_bytes_;
  torch::Tensor frames_, sensors_;  // [E, F, H, W, 3], [E, F, S], oldest first
};

}  // namespace segnav::models::sac
