#include "models/sac/sac_evaluation.h"

#include <algorithm>

#include "models/core/checkpoint.h"
#include "models/sac/sac_observation.h"
#include "sims/core/check.h"
#include "sims/task/intervals.h"

namespace segnav::models::sac {

std::array<float, 2> velocity_command(const float* action, const sim::task::TaskConfig& task) {
  return {std::clamp(action[0], -1.f, 1.f) * task.max_linear_mps, std::clamp(action[1], -1.f, 1.f) * task.max_angular_dps};
}

std::vector<sim::task::Episode> sac_episodes(const SacConfig& config, const std::string& scenes, int per_scene,
                                             std::uint64_t seed, int threads) {
  const auto ids = sim::env::scene_list(scenes);
  sim::env::DatasetRequest request;
  request.scenes = scenes;
  request.count = per_scene * static_cast<int>(ids.size());
  request.seed = seed;
  request.threads = threads;
  return sim::env::generate_dataset(config.task, request).episodes;
}

sim::env::EvaluationResult evaluate_sac(SacPolicy& policy, const SacConfig& config,
                                        const std::vector<sim::task::Episode>& episodes, int envs, int threads,
                                        torch::Device device, bool deterministic, const sim::env::EvaluationHooks& hooks) {
  policy->to(device);
  policy->eval();
  sim::env::EvaluationConfig ec;
  ec.task = config.task;
  ec.envs = envs;
  ec.threads = threads;
  ec.seed = config.train.seed;
  std::unique_ptr<FrameStacker> stack;
  auto wave_hooks = hooks;
  wave_hooks.on_wave_start = [&](sim::env::VectorEnv& v) {
    stack = std::make_unique<FrameStacker>(v.size(), config.model.frame_stack, config.task.camera.height,
                                           config.task.camera.width, config.sensor_size());
    if (hooks.on_wave_start) hooks.on_wave_start(v);
  };
  const auto act = [&](const sim::env::ObservationBatch& obs) {
    stack->push(obs);
    const auto actions = policy->act(stack->frames().to(device), stack->sensors().to(device), deterministic).cpu().contiguous();
    std::vector<std::array<float, 2>> out(static_cast<std::size_t>(obs.envs));
    const auto* a = actions.data_ptr<float>();
    for (int i = 0; i < obs.envs; ++i) out[static_cast<std::size_t>(i)] = velocity_command(a + 2 * i, config.task);
    return out;
  };
  return sim::env::evaluate_continuous(ec, episodes, sac_sensors(config.task), act, wave_hooks);
}

nlohmann::json per_scene_table(const std::vector<sim::task::EpisodeOutcome>& outcomes, float success_distance) {
  std::vector<std::string> order;
  std::map<std::string, std::vector<sim::task::EpisodeOutcome>> by_scene;
  for (const auto& o : outcomes) {
    if (!by_scene.count(o.scene_id)) order.push_back(o.scene_id);
    by_scene[o.scene_id].push_back(o);
  }
  nlohmann::json rows = nlohmann::json::array();
  for (const auto& id : order) {
    const auto s = sim::task::summarise(by_scene[id], success_distance);
    rows.push_back({{"scene", id}, {"episodes", s.episodes}, {"success", s.mean.success}, {"spl", s.mean.spl},
                    {"soft_spl", s.mean.soft_spl}});
  }
  return rows;
}

NavigationScores navigation_scores(const std::vector<sim::task::EpisodeOutcome>& outcomes, float success_distance) {
  std::vector<double> success, spl;
  std::vector<std::string> scenes;
  for (const auto& o : outcomes) {
    const auto m = sim::task::compute_metrics(o, success_distance);
    success.push_back(m.success);
    spl.push_back(m.spl);
    scenes.push_back(o.scene_id);
  }
  return {sim::task::mean_with_interval(success, scenes), sim::task::mean_with_interval(spl, scenes)};
}

namespace {

SacConfig config_of(const CheckpointMeta& meta, const std::string& path) {
  try {
    return SacConfig::from_json(meta.config);
  } catch (const Error& e) {
    throw Error(path + ": the checkpoint's config is not a SAC config (" + e.what() + ")");
  }
}

}  // namespace

LoadedSacPolicy load_sac_policy(const std::string& path) {
  const auto meta = read_checkpoint_meta(path, "");
  SEGNAV_CHECK(meta.model == "sac-policy" || meta.model == "sac",
               path + ": a '" + meta.model + "' checkpoint, but a SAC one ('sac-policy' or 'sac') is needed");
  LoadedSacPolicy out;
  out.config = config_of(meta, path);
  out.policy = SacPolicy(out.config.model, out.config.sensor_size());
  if (meta.model == "sac-policy") {
    load_checkpoint(path, "sac-policy", *out.policy, nullptr);
    return out;
  }
  SacModel model(out.config.model, out.config.sensor_size(), out.config.sac.initial_alpha);
  load_checkpoint(path, "sac", *model, nullptr);
  unflatten_parameters(flatten_parameters(model->acting_parameters()), out.policy->acting_parameters());
  return out;
}

void export_sac_policy(const std::string& training_checkpoint, const std::string& out) {
  auto meta = read_checkpoint_meta(training_checkpoint, "sac");
  auto loaded = load_sac_policy(training_checkpoint);
  meta.model = "sac-policy";
  save_checkpoint(out, meta, *loaded.policy, nullptr);
}

}  // namespace segnav::models::sac
