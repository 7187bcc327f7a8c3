#include "models/sac/sac_observation.h"

#include <cmath>
#include <cstring>

#include "sims/core/check.h"

namespace segnav::models::sac {

std::vector<std::string> sac_sensors(const sim::task::TaskConfig& task) {
  std::vector<std::string> names{"rgb", "velocity", "point_goal"};
  if (task.waypoints > 0) names.push_back("waypoints");
  return names;
}

std::vector<std::string> privileged_inputs(const sim::task::TaskConfig& task) {
  if (task.waypoints <= 0) return {};
  return {std::to_string(task.waypoints) + " waypoints"};
}

void sensor_vector(const sim::env::ObservationBatch& obs, int i, float* out) {
  const auto velocity = obs.sensor("velocity").values<float>();
  const auto goal = obs.sensor("point_goal").values<float>();
  const auto k = static_cast<std::size_t>(i);
  out[0] = velocity[2 * k];
  out[1] = velocity[2 * k + 1];
  const float distance = goal[2 * k], angle = goal[2 * k + 1];
  out[2] = distance * std::cos(angle);
  out[3] = distance * std::sin(angle);
  if (!obs.has("waypoints")) return;
  const auto& waypoints = obs.sensor("waypoints");
  const auto n = waypoints.spec().elements();
  std::memcpy(out + 4, waypoints.values<float>().data() + k * n, sizeof(float) * n);
}

FrameStacker::FrameStacker(int envs, int frame_stack, int height, int width, int sensor_size)
    : envs_(envs), stack_(frame_stack), sensor_size_(sensor_size),
      frame_bytes_(static_cast<std::size_t>(height) * width * 3) {
  frames_ = torch::zeros({envs, frame_stack, height, width, 3}, torch::kUInt8);
  sensors_ = torch::zeros({envs, frame_stack, sensor_size});
}

void FrameStacker::push(const sim::env::ObservationBatch& obs) {
  SEGNAV_CHECK(obs.envs == envs_, "frame stack: " + std::to_string(obs.envs) + " environments, expected " +
                                      std::to_string(envs_));
  const auto& rgb = obs.sensor("rgb");
  SEGNAV_CHECK(rgb.spec().elements() == frame_bytes_, "frame stack: the camera's resolution changed");
  const auto* pixels = rgb.values<std::uint8_t>().data();
  auto* frames = frames_.data_ptr<std::uint8_t>();
  auto* sensors = sensors_.data_ptr<float>();
  std::vector<float> vec(static_cast<std::size_t>(sensor_size_));
  const auto s = static_cast<std::size_t>(sensor_size_);
  for (int i = 0; i < envs_; ++i) {
    sensor_vector(obs, i, vec.data());
    auto* f = frames + static_cast<std::size_t>(i) * stack_ * frame_bytes_;
    auto* v = sensors + static_cast<std::size_t>(i) * stack_ * s;
    const auto* frame = pixels + static_cast<std::size_t>(i) * frame_bytes_;
    if (obs.episode_start[static_cast<std::size_t>(i)]) {
      for (int k = 0; k < stack_; ++k) {
        std::memcpy(f + k * frame_bytes_, frame, frame_bytes_);
        std::memcpy(v + k * s, vec.data(), sizeof(float) * s);
      }
      continue;
    }
    std::memmove(f, f + frame_bytes_, (stack_ - 1) * frame_bytes_);
    std::memcpy(f + (stack_ - 1) * frame_bytes_, frame, frame_bytes_);
    std::memmove(v, v + s, (stack_ - 1) * s * sizeof(float));
    std::memcpy(v + (stack_ - 1) * s, vec.data(), sizeof(float) * s);
  }
}

torch::Tensor FrameStacker::frames() const { return frames_.clone(); }

torch::Tensor FrameStacker::sensors() const { return sensors_.flatten(1).clone(); }

const std::uint8_t* FrameStacker::newest_frame(int i) const {
  return frames_.data_ptr<std::uint8_t>() + (static_cast<std::size_t>(i) * stack_ + stack_ - 1) * frame_bytes_;
}

const float* FrameStacker::newest_sensors(int i) const {
  return sensors_.data_ptr<float>() + (static_cast<std::size_t>(i) * stack_ + stack_ - 1) * sensor_size_;
}

}  // namespace segnav::models::sac
