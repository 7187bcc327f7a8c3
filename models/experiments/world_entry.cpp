// `segnav experiment world`: the premises both papers' methods rest on, in houses and apartments
// (world_experiment.h).
#include "models/experiments/experiment.h"
#include "models/world/world_experiment.h"

namespace segnav::models::experiments {
namespace {

using Request = world::WorldExperimentRequest;
using World = world::WorldSpec;

const FieldTable<Request>& world_table() {
  static const auto t = FieldTable<Request>()
      .add("episodes", &Request::episodes, "episodes generated per split", {1, 100000})
      .flag("--count")
      .add("house_segmenter", &Request::houses, &World::segmenter, "segmenter trained on house frames").path("server")
      .add("house_goalreacher", &Request::houses, &World::goalreacher, "GoalReacher trained in houses").path("server")
      .add("segmenter", &Request::apartments, &World::segmenter, "segmenter trained on apartment frames").path("server")
      .add("goalreacher", &Request::apartments, &World::goalreacher, "GoalReacher trained in apartments").path("server")
      .add("house_prior_scenes", &Request::houses, &World::prior_scenes, "houses the layout oracles' prior is counted over")
      .add("prior_scenes", &Request::apartments, &World::prior_scenes,
           "apartments the layout oracles' prior is counted over")
      .add("objectgoal_config", &Request::objectgoal_config, "ObjectGoal task config, both worlds").path("server")
      .add("objectnav_config", &Request::objectnav_config, "ObjectNav task config, both worlds").path("server")
      .add("with_apartments", &Request::with_apartments, "the apartments' contrast column").flag("--houses-only")
      .add("envs", &Request::envs, "environments run side by side", {1, 64})
      .add("threads", &Request::threads, "worker and torch threads", {1, 64})
      .add("device", &Request::device, "cpu | cuda[:N]");
  return t;
}

ExperimentPlan plan_world(const nlohmann::json& options, const OptionName& shown) {
  const auto r = read_request(world_table(), options, shown);
  ExperimentPlan plan;
  plan.output_name = "world";
  plan.describe = std::to_string(r.episodes) + " generated episodes per split";
  plan.threads = r.threads;
  plan.run = [r](const Progress& progress) {
    auto result = world::run_world_experiment(r, progress);
    return output_of(std::move(result.json), std::move(result.markdown), std::move(result.tables));
  };
  plan.write_page = world::write_world_into_page;
  return plan;
}

}  // namespace

void register_world_experiment(ExperimentRegistry& registry) {
  registry.add({"world",
                "the papers' premises in houses (val-house, val-house-atypical) and apartments (val, val-atypical): the "
                "follower, the segmenter's mIoU, the GoalReacher on GT vs predicted masks, the layout oracles",
                "docs/results/houses.md",
                world_table().schema(Request{}),
                plan_world});
}

}  // namespace segnav::models::experiments
