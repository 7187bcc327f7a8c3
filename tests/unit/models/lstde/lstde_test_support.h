// Shared by the L-sTDE tests: a tiny model, two layout priors, a two-environment observation
// batch, a-bar's logits under the zero intervention, and the shipped checkpoints' configs.
#pragma once

#include <algorithm>
#include <cstdint>
#include <string>
#include <vector>

#include "models/lstde/layout_estimator.h"
#include "models/lstde/lstde_config.h"
#include "models/lstde/lstde_net.h"
#include "models/policy/policy.h"
#include "models/rl/trainer.h"
#include "sims/env/observations.h"
#include "sims/env/sensors.h"
#include "sims/scene/categories.h"
#include "sims/task/task_config.h"

namespace segnav::models::lstde::test {

inline constexpr int K = sim::kCategoryCount;
inline constexpr int kSide = 8;

inline LstdeModelConfig tiny_model() {
  LstdeModelConfig m;
  m.resolution = 16;
  m.base_channels = 4;
  m.compress_channels = 4;
  m.visual_dim = 8;
  m.object_dim = 8;
  m.hidden_size = 16;
  m.category_embedding = 4;
  m.action_embedding = 4;
  return m;
}

inline LayoutPrior uniform_prior() {
  std::vector<std::vector<double>> co(K, std::vector<double>(K, 1.0));
  return LayoutPrior::from_co_detections(co);
}

// Two environments on an 8 x 8 camera: env 0 sees a chair (id 3) in its left half at 2 m and two
// chair instances; env 1 sees nothing but walls (id 1) at 4 m. Both look for a chair.
inline sim::env::ObservationBatch batch(int previous_action = -1) {
  sim::task::TaskConfig task = sim::task::TaskConfig::objectnav();
  task.camera.width = task.camera.height = kSide;
  sim::env::ObservationBatch obs;
  obs.envs = 2;
  obs.height = obs.width = kSide;
  for (const auto& spec : sim::env::resolve_sensors(task, LstdeObservationEncoder::sensors()))
    obs.sensors[spec.name] = sim::env::SensorBuffer(spec, 2);
  auto semantic = obs.get<std::uint8_t>("semantic");
  auto depth = obs.get<float>("depth");
  for (int y = 0; y < kSide; ++y)
    for (int x = 0; x < kSide; ++x) {
      const int p = y * kSide + x;
      semantic[p] = x < kSide / 2 ? sim::category::kChair : sim::category::kWall;
      depth[p] = 2.f;
      semantic[kSide * kSide + p] = sim::category::kWall;
      depth[kSide * kSide + p] = 4.f;
    }
  auto detections = obs.get<std::int32_t>("detections");
  std::fill(detections.begin(), detections.end(), 0);
  detections[sim::category::kChair] = 2;
  detections[sim::category::kWall] = 1;
  detections[K + sim::category::kWall] = 1;
  for (auto& g : obs.get<std::int32_t>("goal_category")) g = sim::category::kChair;
  for (auto& a : obs.get<std::int32_t>("previous_action")) a = previous_action;
  auto gps = obs.get<float>("gps_compass");
  std::fill(gps.begin(), gps.end(), 0.f);
  obs.active = {1, 1};
  obs.episode_start = {1, 1};
  return obs;
}

// a-bar's logits under the zero intervention at the first step of an episode.
inline torch::Tensor zero_abar_logits(LstdeNet& net, const LstdeObservationEncoder& encoder,
                                      const policy::PolicyInput& fact) {
  auto gen = at::detail::createCPUGenerator(1);
  torch::NoGradGuard no_grad;
  const auto abar = encoder.counterfactual(fact, Intervention::kZero, gen);
  return net->act(abar, net->initial_state(static_cast<int>(fact.features.size(0)), torch::kCPU)).logits;
}

inline LstdeModelConfig experience_model() {
  auto m = tiny_model();
  m.experience_path = true;
  m.layout_objects_only = true;
  return m;
}

// A prior in which chairs are mostly seen with beds: w's chair row differs from uniform_prior's.
inline LayoutPrior chairs_with_beds_prior() {
  std::vector<std::vector<double>> co(K, std::vector<double>(K, 1.0));
  co[sim::category::kChair][sim::category::kBed] = 60.0;
  return LayoutPrior::from_co_detections(co);
}

// The config a shipped checkpoint (models/checkpoints/FILE) was trained with.
inline LstdeConfig shipped_config(const std::string& file) {
  const std::string path = std::string(SEGNAV_SOURCE_DIR) + "/models/checkpoints/" + file;
  return LstdeConfig::from_json(rl::checkpoint_config(path, "lstde", {}, false));
}

}  // namespace segnav::models::lstde::test
