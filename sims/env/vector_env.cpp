#include "sims/env/vector_env.h"

#include <algorithm>

#include "sims/core/check.h"
#include "sims/env/scene_library.h"

namespace segnav::sim::env {

VectorEnv::VectorEnv(const VectorEnvConfig& config, std::vector<std::vector<task::Episode>> episodes)
    : pool_(config.threads) {
  const int n = static_cast<int>(config.scene_ids.size());
  SEGNAV_CHECK(n > 0, "a vectorised environment needs at least one scene");
  SEGNAV_CHECK(episodes.empty() || static_cast<int>(episodes.size()) == n,
               "one episode list per environment expected");
  config.task.validate();
  const auto specs = resolve_sensors(config.task, config.sensors.empty() ? default_sensors(config.task) : config.sensors);
  const std::uint32_t outputs = render_outputs(specs);
  envs_.resize(static_cast<std::size_t>(n));
  std::vector<std::string> errors(static_cast<std::size_t>(n));
  pool_.parallel_for(n, [&](int i, int) {
    const auto k = static_cast<std::size_t>(i);
    try {
      Scene scene = load_scene_by_id(config.scene_ids[k], config.scenes);
      const std::string id = scene.name.empty() ? config.scene_ids[k] : scene.name;
      auto assets = std::make_shared<SceneAssets>(id, std::move(scene), config.task);
      envs_[k] = std::make_unique<Environment>(assets, config.task, config.seed + static_cast<std::uint64_t>(i),
                                               episodes.empty() ? std::vector<task::Episode>{} : episodes[k], outputs);
    } catch (const std::exception& e) {
      errors[k] = e.what();
    }
  });
  for (const auto& e : errors) SEGNAV_CHECK(e.empty(), e);

  const auto& cam = config.task.camera;
  batch_.envs = n;
  batch_.height = cam.height;
  batch_.width = cam.width;
  for (const auto& spec : specs) batch_.sensors.emplace(spec.name, SensorBuffer(spec, n));
  batch_.episode_start.assign(static_cast<std::size_t>(n), 0);
  batch_.active.assign(static_cast<std::size_t>(n), 0);
  batch_.reward.assign(static_cast<std::size_t>(n), 0.f);
  batch_.done.assign(static_cast<std::size_t>(n), 0);
  batch_.outcome.assign(static_cast<std::size_t>(n), std::nullopt);
  for (int i = 0; i < n; ++i) gather(i);
}

void VectorEnv::gather(int i) {
  const Environment& e = *envs_[static_cast<std::size_t>(i)];
  for (auto& [name, buffer] : batch_.sensors) fill_sensor(buffer.spec(), e, buffer.env_bytes(i));
  const auto k = static_cast<std::size_t>(i);
  batch_.episode_start[k] = !e.idle() && e.steps() == 0;
  batch_.active[k] = !e.idle();
}

const ObservationBatch& VectorEnv::step(const std::vector<nav::Action>& actions) {
  SEGNAV_CHECK(actions.size() == envs_.size(), "expected " + std::to_string(envs_.size()) + " actions, got " +
                                                   std::to_string(actions.size()));
  pool_.parallel_for(size(), [&](int i, int) {
    const auto k = static_cast<std::size_t>(i);
    const StepResult r = envs_[k]->step(actions[k]);
    batch_.reward[k] = r.reward;
    batch_.done[k] = r.done;
    batch_.outcome[k] = r.outcome;
    gather(i);
  });
  return batch_;
}

const ObservationBatch& VectorEnv::step_continuous(const std::vector<std::array<float, 2>>& actions) {
  SEGNAV_CHECK(actions.size() == envs_.size(), "expected " + std::to_string(envs_.size()) + " actions, got " +
                                                   std::to_string(actions.size()));
  pool_.parallel_for(size(), [&](int i, int) {
    const auto k = static_cast<std::size_t>(i);
    const StepResult r = envs_[k]->step_continuous(actions[k][0], actions[k][1]);
    batch_.reward[k] = r.reward;
    batch_.done[k] = r.done;
    batch_.outcome[k] = r.outcome;
    gather(i);
  });
  return batch_;
}

bool VectorEnv::all_idle() const {
  return std::all_of(envs_.begin(), envs_.end(), [](const auto& e) { return e->idle(); });
}

}  // namespace segnav::sim::env
