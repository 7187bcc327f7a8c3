// A named sensor of an observation batch as a tensor over its memory (no copy): [N, shape...] in
// the sensor's element type (uint8, int32, float). The batch must outlive the tensor, or convert
// or copy it first. Throws segnav::Error when the sensor is not in the batch.
#pragma once

#include <torch/torch.h>

#include <string>
#include <vector>

#include "sims/env/observations.h"

namespace segnav::models {

inline torch::Tensor sensor_tensor(const sim::env::ObservationBatch& obs, const std::string& name) {
  const auto& buffer = obs.sensor(name);
  std::vector<int64_t> sizes{obs.envs};
  for (int d : buffer.spec().shape) sizes.push_back(d);
  switch (buffer.spec().type) {
    case sim::env::SensorType::kUInt8:
      return torch::from_blob(const_cast<std::uint8_t*>(buffer.values<std::uint8_t>().data()), sizes, torch::kUInt8);
    case sim::env::SensorType::kInt32:
      return torch::from_blob(const_cast<std::int32_t*>(buffer.values<std::int32_t>().data()), sizes, torch::kInt);
    case sim::env::SensorType::kFloat32:
      return torch::from_blob(const_cast<float*>(buffer.values<float>().data()), sizes, torch::kFloat);
  }
  return {};
}

}  // namespace segnav::models
