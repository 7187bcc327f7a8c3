// SAC PointGoal: a policy from segnav export sac (or a learner checkpoint) with continuous
// control on PointGoal episodes, as Table 2 runs it. The shortest path's next waypoints, when its
// config reads them, are a privileged input ("sac[10 waypoints]").
#include "models/agents/agent_registry.h"
#include "models/core/torch_runtime.h"
#include "models/sac/sac_evaluation.h"
#include "models/sac/sac_observation.h"

namespace segnav::models::agents {
namespace {

struct NoOptions {};

}  // namespace

void register_sac_agent(AgentRegistry& registry) {
  auto e = learned_agent("sac",
                         "a SAC PointGoal policy: RGB, velocity and the point goal (and the shortest path's "
                         "waypoints where its config reads them) into continuous linear and angular velocity",
                         "sac");
  e.options = AgentOptions::of(FieldTable<NoOptions>());
  e.privileged = [](const nlohmann::json&, const AgentInputs& inputs) {
    return sac::privileged_inputs(sac::load_sac_policy(inputs.checkpoint).config.task);
  };
  e.evaluate_continuous = [](const nlohmann::json&, const AgentInputs& inputs, const std::vector<sim::task::Episode>& episodes,
                             int envs) {
    for (const auto& ep : episodes)
      SEGNAV_CHECK(ep.object_category.empty(), "episode " + ep.episode_id + " is an object episode ('" + ep.object_category +
                                                   "'); SAC navigates to points: make the file with segnav episodes "
                                                   "generate --task pointgoal");
    configure_torch(inputs.threads);
    auto loaded = sac::load_sac_policy(inputs.checkpoint);
    const auto result = sac::evaluate_sac(loaded.policy, loaded.config, episodes, envs, inputs.threads,
                                          parse_device(inputs.device), !inputs.sample);
    const float success_distance = loaded.config.task.success_distance;
    auto out = result.to_json(success_distance);
    const auto privileged = sac::privileged_inputs(loaded.config.task);
    out["privileged"] = privileged;
    out["agent"] = agent_label("sac", privileged);
    out["task"] = "pointgoal";
    out["per_scene"] = sac::per_scene_table(result.outcomes, success_distance);
    return out;
  };
  registry.add(std::move(e));
}

}  // namespace segnav::models::agents
