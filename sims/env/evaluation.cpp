#include "sims/env/evaluation.h"

#include <algorithm>
#include <atomic>
#include <iterator>
#include <chrono>
#include <map>
#include <mutex>
#include <optional>

#include "sims/core/check.h"
#include "sims/core/thread_pool.h"

#include "sims/env/scene_library.h"
#include "sims/scene/procgen.h"
#include "sims/task/intervals.h"

namespace segnav::sim::env {

nlohmann::json EvaluationResult::to_json(float success_distance) const {
  nlohmann::json j = task::to_json(summary);
  nlohmann::json episodes = nlohmann::json::array();
  // 95 % intervals of the means (scenes resampled: their episodes are not independent).
  std::vector<double> success, spl, soft_spl;
  std::vector<std::string> scenes;
  for (const auto& o : outcomes) {
    const auto m = task::compute_metrics(o, success_distance);
    episodes.push_back(task::to_json(o, m));
    success.push_back(m.success);
    spl.push_back(m.spl);
    soft_spl.push_back(m.soft_spl);
    scenes.push_back(o.scene_id);
  }
  j["episodes"] = episodes;
  j["intervals"] = {{"success", task::mean_with_interval(success, scenes)},
                    {"spl", task::mean_with_interval(spl, scenes)},
                    {"soft_spl", task::mean_with_interval(soft_spl, scenes)}};
  j["seconds"] = seconds;
  j["steps"] = steps;
  return j;
}

namespace {

// Episodes grouped by scene, waves of config.envs scenes side by side; `step` advances the
// vectorised environment one step and returns its observations.
EvaluationResult run_waves(const EvaluationConfig& config, const std::vector<task::Episode>& episodes,
                           const std::vector<std::string>& sensors,
                           const std::function<const ObservationBatch&(VectorEnv&)>& step, const EvaluationHooks& hooks) {
  const auto start = std::chrono::steady_clock::now();
  std::map<std::string, std::vector<task::Episode>> by_scene;
  for (const auto& e : episodes) by_scene[e.scene_id].push_back(e);
  std::vector<std::pair<std::string, std::vector<task::Episode>>> groups(by_scene.begin(), by_scene.end());

  EvaluationResult result;
  const std::size_t wave = static_cast<std::size_t>(std::max(1, config.envs));
  bool stopped = false;
  for (std::size_t first = 0; first < groups.size() && !stopped; first += wave) {
    VectorEnvConfig vc;
    vc.task = config.task;
    vc.scenes = config.scenes;
    vc.seed = config.seed + first;
    vc.threads = config.threads;
    vc.sensors = sensors;
    std::vector<std::vector<task::Episode>> lists;
    for (std::size_t g = first; g < std::min(groups.size(), first + wave); ++g) {
      vc.scene_ids.push_back(groups[g].first);
      lists.push_back(groups[g].second);
    }
    VectorEnv envs(vc, lists);
    if (hooks.on_wave_start) hooks.on_wave_start(envs);
    while (!envs.all_idle() && !stopped) {
      const auto& obs = step(envs);
      for (const auto& o : obs.outcome)
        if (o) {
          result.outcomes.push_back(*o);
          if (hooks.on_episode) hooks.on_episode(*o);
        }
      for (int i = 0; i < envs.size(); ++i) result.steps += !envs.env(i).idle() || obs.done[static_cast<std::size_t>(i)];
      if (hooks.on_step && !hooks.on_step(envs)) stopped = true;
    }
  }
  result.summary = task::summarise(result.outcomes, config.task.success_distance);
  result.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  return result;
}

}  // namespace

EvaluationResult evaluate(const EvaluationConfig& config, const std::vector<task::Episode>& episodes, Agent& agent,
                          const EvaluationHooks& hooks) {
  return run_waves(
      config, episodes, agent.sensors(),
      [&](VectorEnv& envs) -> const ObservationBatch& {
        SimulatorAccess sim(envs);
        return envs.step(agent.drive(sim));
      },
      hooks);
}

EvaluationResult evaluate_continuous(const EvaluationConfig& config, const std::vector<task::Episode>& episodes,
                                     const std::vector<std::string>& sensors, const ContinuousPolicy& act,
                                     const EvaluationHooks& hooks) {
  SEGNAV_CHECK(config.task.continuous, "evaluate_continuous: the task has discrete actions");
  return run_waves(
      config, episodes, sensors,
      [&](VectorEnv& envs) -> const ObservationBatch& { return envs.step_continuous(act(envs.observations())); }, hooks);
}

task::EpisodeDataset generate_dataset(const task::TaskConfig& task, const DatasetRequest& request,
                                      const std::function<void(int, int)>& progress, std::vector<std::string>* skipped) {
  SEGNAV_CHECK(request.count >= 1, "episode count must be at least 1");
  const auto ids = scene_list(request.scenes, request.search.scene_dir);
  const bool files = !is_scene_set(request.scenes);
  const bool balanced = request.balanced && task.kind != task::TaskKind::kPointGoal;
  const std::string& placement = request.goal_placement;
  // A placement filter looks at every scene: many hold no goal placed so.
  const int scenes_used =
      placement.empty() ? std::min<int>(static_cast<int>(ids.size()), request.count) : static_cast<int>(ids.size());
  SEGNAV_CHECK(placement.empty() || placement == "typical" || placement == "atypical",
               "goal placement must be typical or atypical, not '" + placement + "'");
  SEGNAV_CHECK(placement.empty() || task.kind != task::TaskKind::kPointGoal,
               "a goal placement filter needs an object task (PointGoal goals are points)");
  // Balancing picks from a sample this many times larger (rare categories need the room); so does
  // a placement filter, which keeps a share of what is sampled.
  constexpr int kBalanceOversample = 4, kPlacementOversample = 8;
  const int per_scene = (request.count + scenes_used - 1) / scenes_used * (balanced ? kBalanceOversample : 1) *
                        (placement.empty() ? 1 : kPlacementOversample);
  std::vector<std::vector<task::Episode>> per(static_cast<std::size_t>(scenes_used));
  std::vector<std::string> errors(static_cast<std::size_t>(scenes_used));
  std::atomic<int> done{0};
  std::mutex progress_mutex;
  ThreadPool pool(request.threads);
  pool.parallel_for(scenes_used, [&](int i, int) {
    const auto k = static_cast<std::size_t>(i);
    std::optional<Scene> scene;
    try {
      scene = load_scene_by_id(ids[k], request.search);
      SceneAssets assets(ids[k], std::move(*scene), task);
      per[k] = generate_episodes(assets, task, per_scene, request.seed * 1000003 + k);
      if (per[k].empty())
        errors[k] = task.kind != task::TaskKind::kPointGoal && assets.goal_categories_present(task.success_distance).empty()
                        ? "no reachable goal category: no instance of the task's goal categories can be reached "
                          "from the largest navigable area"
                        : "no " + std::string(task_kind_name(task.kind)) + " episode fits this scene (no start within " +
                              std::to_string(task.min_start_distance) + ".." + std::to_string(task.max_start_distance) +
                              " m of a goal)";
      if (!placement.empty() && errors[k].empty())
        std::erase_if(per[k], [&](const task::Episode& e) {
          const auto category = category_from_table_name(e.object_category);
          return !category || placement != goal_placement_name(goal_placement(assets.scene, *category));
        });
    } catch (const std::exception& e) {
      // A scene that loaded but failed in navigation has no navigable area for this agent.
      errors[k] = (scene ? "no navigable area at the agent's height: " : "") + std::string(e.what());
    }
    std::lock_guard<std::mutex> lock(progress_mutex);
    if (progress) progress(++done, scenes_used);
  });
  task::EpisodeDataset dataset;
  for (std::size_t k = 0; k < per.size(); ++k) {
    if (errors[k].empty()) continue;
    SEGNAV_CHECK(!files, "scene " + ids[k] + " refused: " + errors[k]);
    if (skipped) skipped->push_back(ids[k] + ": " + errors[k]);
  }
  std::string nothing_fits = "no scene of '" + request.scenes + "' could host a " + task_kind_name(task.kind) + " episode";
  if (placement == "atypical") nothing_fits += " whose goal stands atypically (atypical goals are in the *-atypical scene sets)";
  if (placement == "typical") nothing_fits += " whose goal stands typically (no goal category with a typical room kind)";
  nlohmann::json per_category = nlohmann::json::object();
  if (!balanced) {
    for (auto& scene : per)
      for (auto& e : scene)
        if (static_cast<int>(dataset.episodes.size()) < request.count) dataset.episodes.push_back(std::move(e));
  } else {
    // Each category's episodes in scene round-robin order, so a category's share is spread over
    // the scenes; then the first `target` of each (the first categories take the remainder).
    std::map<std::string, std::vector<task::Episode>> by_category;
    for (std::size_t i = 0, more = 1; more; ++i) {
      more = 0;
      for (auto& scene : per)
        if (i < scene.size()) {
          by_category[scene[i].object_category].push_back(scene[i]);
          more = 1;
        }
    }
    const int categories = static_cast<int>(by_category.size());
    SEGNAV_CHECK(categories > 0, nothing_fits);
    int c = 0;
    for (auto& [category, list] : by_category) {
      const int target = request.count / categories + (c++ < request.count % categories ? 1 : 0);
      const int taken = std::min<int>(target, static_cast<int>(list.size()));
      if (taken < target && skipped)
        skipped->push_back("category " + category + ": " + std::to_string(taken) + " of " + std::to_string(target) +
                           " episodes (the scenes hold no more)");
      std::move(list.begin(), list.begin() + taken, std::back_inserter(dataset.episodes));
      per_category[category] = taken;
    }
    std::stable_sort(dataset.episodes.begin(), dataset.episodes.end(),
                     [](const task::Episode& a, const task::Episode& b) { return a.scene_id < b.scene_id; });
  }
  SEGNAV_CHECK(!dataset.episodes.empty(), nothing_fits);
  dataset.extra["segnav"] = {{"task", task.to_json()}, {"scenes", request.scenes}, {"seed", request.seed}};
  if (!placement.empty()) dataset.extra["segnav"]["goal_placement"] = placement;
  const LoadOptions& load = request.search.load;
  nlohmann::json scene_load = nlohmann::json::object();
  for (const auto& [key, value] : {std::pair{"up", load.up}, std::pair{"front", load.front},
                                   std::pair{"stage_config", load.stage_config},
                                   std::pair{"categories", load.categories_file}})
    if (!value.empty()) scene_load[key] = value;
  if (!scene_load.empty()) dataset.extra["segnav"]["scene_load"] = scene_load;
  if (balanced) dataset.extra["segnav"]["balanced"] = per_category;
  return dataset;
}

nlohmann::json bench_env(const task::TaskConfig& task, int envs, int steps, int threads, const std::string& agent,
                         const std::string& scenes) {
  SEGNAV_CHECK(agent == "random" || agent == "follower", "bench env: agent random or follower, not '" + agent + "'");
  VectorEnvConfig vc;
  vc.task = task;
  vc.scene_ids = scene_ids(scene_set(scenes + ":" + std::to_string(envs)));
  vc.threads = threads;
  VectorEnv vector_env(vc);
  RandomAgent random(1);
  ShortestPathAgent follower;
  std::vector<std::vector<nav::Action>> random_actions;
  for (int s = 0; s < 64; ++s) random_actions.push_back(random.act(vector_env.observations()));
  SimulatorAccess sim(vector_env);
  double planning_s = 0;
  auto actions = [&](int s) {
    if (agent == "random") return random_actions[static_cast<std::size_t>(s % 64)];
    const auto begin = std::chrono::steady_clock::now();
    auto a = follower.drive(sim);
    planning_s += std::chrono::duration<double>(std::chrono::steady_clock::now() - begin).count();
    return a;
  };
  // Warm up until every scene has computed the distance fields of its goal categories (once per
  // scene, then cached): the steady state is what training sees.
  for (int s = 0; s < 4 * task.max_steps; ++s) vector_env.step(actions(s));
  planning_s = 0;
  double stepping_s = 0;
  int episodes = 0;
  const int iterations = std::max(1, steps / envs);
  for (int s = 0; s < iterations; ++s) {
    const auto chosen = actions(s);
    const auto begin = std::chrono::steady_clock::now();
    const auto& obs = vector_env.step(chosen);
    stepping_s += std::chrono::duration<double>(std::chrono::steady_clock::now() - begin).count();
    for (auto d : obs.done) episodes += d;
  }
  const long long total = static_cast<long long>(iterations) * envs;
  return {{"agent", agent},
          {"envs", envs},
          {"threads", threads},
          {"width", task.camera.width},
          {"height", task.camera.height},
          {"rgb", task.rgb},
          {"steps", total},
          {"episodes_finished", episodes},
          {"mean_episode_steps", static_cast<double>(total) / std::max(1, episodes)},
          {"seconds", stepping_s},
          {"steps_per_s", total / stepping_s},
          {"ms_per_step", 1000 * stepping_s / total},
          {"follower_planning_ms_per_step", 1000 * planning_s / total}};
}

}  // namespace segnav::sim::env
