// `segnav experiment embodiment`: the embodiment paper's Table 2 (--part navigation: PointGoal SPL
// per scene, SAC policy; sac_experiment.h) and Table 3 (--part downstream: five 3D tasks, the SAC
// encoder against scratch; downstream_experiment.h).
#include "models/core/test_ledger.h"
#include "models/downstream/downstream_experiment.h"
#include "models/experiments/experiment.h"
#include "models/sac/sac_experiment.h"
#include "sims/env/scene_library.h"

namespace segnav::models::experiments {
namespace {

struct EmbodimentOptions {
  std::string part = "navigation";
  // Navigation's policy, or downstream's pretrained encoder (default for both: the reference,
  // sac_pointgoal_drq.pt).
  std::string checkpoint;
  sac::SacEvaluationPlan navigation;
  std::vector<std::string> compare;  // navigation: further policies on the same episodes
  std::vector<std::string> tasks = downstream::DownstreamExperimentRequest{}.tasks;
  std::vector<std::string> inits = downstream::DownstreamExperimentRequest{}.inits;
  int seeds = downstream::DownstreamExperimentRequest{}.seeds;
  std::string schedule;  // downstream config JSON (empty: the built-in DownstreamConfig)
  long long steps = 0;   // 0: the schedule's
  bool freeze_encoder = false;
  bool test = false;
  std::string select_on;  // downstream: a selection split measured instead of val, for a choice
  std::string data_dir = downstream::DownstreamExperimentRequest{}.data_dir;
  std::string runs_dir = downstream::DownstreamExperimentRequest{}.runs_dir;
  downstream::DownstreamDataSizes data;
  int threads = 2;
  std::string device = "cpu";
};

using O = EmbodimentOptions;
using Sizes = downstream::DownstreamDataSizes;

const FieldTable<O>& embodiment_table() {
  static const auto t = FieldTable<O>()
      .choice("part", &O::part, {"navigation", "downstream"}, "navigation (Table 2) or downstream (Table 3)")
      .add("checkpoint", &O::checkpoint,
           "SAC policy (segnav export sac) or learner checkpoint: navigation's policy, or downstream's pretrained "
           "encoder (empty: models/checkpoints/sac_pointgoal_drq.pt, the reference)")
      .flag("--ckpt").path("server")
      .add("scenes", &O::navigation, &sac::SacEvaluationPlan::scenes, "navigation: evaluation scenes")
      .add("episodes_per_scene", &O::navigation, &sac::SacEvaluationPlan::episodes_per_scene,
           "navigation: PointGoal episodes per scene", {1, 100000})
      .add("seed", &O::navigation, &sac::SacEvaluationPlan::seed, "navigation: episode seed")
      .add("envs", &O::navigation, &sac::SacEvaluationPlan::envs, "navigation: environments run side by side", {1, 64})
      .add("compare", &O::compare,
           "navigation: further SAC policies run on the same episodes, one row each in the table by what the "
           "policy reads (e.g. models/checkpoints/sac_pointgoal_no_waypoints.pt)")
      .path("server")
      .add("tasks", &O::tasks, "downstream: tasks")
      .add("inits", &O::inits, "downstream: encoder initialisations (scratch, pretrained)")
      .add("seeds", &O::seeds, "downstream: seeds per task and initialisation", {1, 100})
      .add("schedule", &O::schedule,
           "downstream: the training schedule, a downstream config JSON (empty: the built-in DownstreamConfig)")
      .flag("--config").path("server")
      .add("steps", &O::steps, "downstream: optimiser steps per run, the flows' too (0: the schedule's)", {0, 1e9})
      .add("freeze_encoder", &O::freeze_encoder,
           "downstream: train the heads only, over fixed encoders (the results page's section 'experiment "
           "embodiment downstream frozen')")
      .add("test", &O::test,
           "downstream: also measure every run's final network on the test scenes' data, once (the test table; "
           "the encoder goes through its test ledger)")
      .flag("--with-test")
      .add("select_on", &O::select_on,
           "downstream: measure on this selection split's data instead of val's, for a choice (val-select or "
           "val-house-select; the results page is not written, and nothing from it is reported)")
      .add("data_dir", &O::data_dir, "downstream: dataset folder (generated when missing)").flag("--data").path("data")
      .add("runs_dir", &O::runs_dir, "downstream: finished runs, kept so an interrupted experiment continues")
      .flag("--runs").path("data")
      .add("pose_pairs", &O::data, &Sizes::pose_train, "downstream: training pose pairs", {1, 1e7})
      .add("geometry_frames", &O::data, &Sizes::geometry_train, "downstream: training depth/normal frames", {1, 1e7})
      .add("motion_clips", &O::data, &Sizes::motion_train, "downstream: training flow clips", {1, 1e7})
      .add("val_pose_pairs", &O::data, &Sizes::pose_val, "downstream: val pose pairs", {1, 1e7})
      .add("val_geometry_frames", &O::data, &Sizes::geometry_val, "downstream: val depth/normal frames", {1, 1e7})
      .add("val_motion_clips", &O::data, &Sizes::motion_val, "downstream: val flow clips", {1, 1e7})
      .add("resolution", &O::data, &Sizes::width, "downstream: image width and height of the datasets", {32, 512})
      .add("threads", &O::threads, "worker and torch threads", {1, 64})
      .add("device", &O::device, "cpu | cuda[:N]");
  return t;
}

ExperimentPlan plan_navigation(const O& o) {
  sac::EmbodimentNavigationRequest r;
  static_cast<sac::SacEvaluationPlan&>(r) = o.navigation;
  r.threads = o.threads;
  r.device = o.device;
  r.checkpoint = o.checkpoint.empty() ? "models/checkpoints/sac_pointgoal_drq.pt" : o.checkpoint;
  r.compare = o.compare;
  ExperimentPlan plan;
  plan.output_name = "embodiment_navigation";
  plan.describe = std::to_string(r.episodes_per_scene) + " PointGoal episodes per scene of " + r.scenes;
  plan.threads = o.threads;
  if (touches_test_split(r.scenes)) {
    plan.test_checkpoints = r.compare;
    plan.test_checkpoints.insert(plan.test_checkpoints.begin(), r.checkpoint);
  }
  plan.run = [r](const Progress&) {
    auto result = sac::run_embodiment_navigation(r);
    return output_of(std::move(result.json), std::move(result.markdown), std::move(result.tables));
  };
  plan.write_page = sac::write_embodiment_into_readme;
  return plan;
}

ExperimentPlan plan_downstream(const O& o, const OptionName& shown) {
  downstream::DownstreamExperimentRequest r;
  if (!o.schedule.empty())
    r.schedule = read_option_file("schedule", shown, [&] { return downstream::DownstreamConfig::load(o.schedule); });
  if (o.steps > 0) {  // every task's, the flows' too
    r.schedule.steps = o.steps;
    r.schedule.flow_steps = 0;
  }
  if (o.freeze_encoder) r.schedule.freeze_encoder = true;
  r.schedule.encoder = o.checkpoint.empty() ? "models/checkpoints/sac_pointgoal_drq.pt" : o.checkpoint;
  r.tasks = o.tasks;
  r.inits = o.inits;
  r.seeds = o.seeds;
  r.test = o.test;
  if (!o.select_on.empty()) {
    if (!sim::env::is_selection_set(o.select_on))
      throw OptionError("select_on", shown("select_on") + ": a selection split (val-select, val-house-select), not '" +
                                         o.select_on + "'");
    if (o.test) throw OptionError("select_on", shown("select_on") + ": a choice does not measure test; leave out " + shown("test"));
    r.measure_on = o.select_on;
  }
  r.data = o.data;
  r.data.height = r.data.width;
  r.data_dir = o.data_dir;
  r.runs_dir = o.runs_dir;
  r.threads = o.threads;
  r.device = o.device;
  ExperimentPlan plan;
  const bool frozen = r.schedule.freeze_encoder;
  const bool selection = r.measure_on != "val";
  plan.output_name = std::string(frozen ? "embodiment_downstream_frozen" : "embodiment_downstream") + (selection ? "_select" : "");
  plan.describe = std::to_string(r.tasks.size()) + " tasks x " + std::to_string(r.inits.size()) + " initialisations x " +
                  std::to_string(r.seeds) + " seeds";
  plan.threads = o.threads;
  if (r.test) plan.test_checkpoints = {r.schedule.encoder};
  plan.run = [r](const Progress& progress) {
    auto result = downstream::run_downstream_experiment(r, progress);
    return output_of(std::move(result.json), std::move(result.markdown), std::move(result.tables));
  };
  if (!selection)  // a choice is not reported: no page
    plan.write_page = [frozen](const std::string& page, const std::string& markdown) {
      downstream::write_downstream_into_readme(page, markdown, frozen);
    };
  return plan;
}

ExperimentPlan plan_embodiment(const nlohmann::json& options, const OptionName& shown) {
  const auto o = read_request(embodiment_table(), options, shown);
  return o.part == "navigation" ? plan_navigation(o) : plan_downstream(o, shown);
}

}  // namespace

void register_embodiment_experiment(ExperimentRegistry& registry) {
  registry.add({"embodiment",
                "the embodiment paper: part navigation, Table 2 (PointGoal SPL per scene, SAC policy); part downstream, "
                "Table 3 (five 3D tasks, SAC-pretrained encoder vs from scratch)",
                "docs/results/embodiment.md",
                embodiment_table().schema(O{}),
                plan_embodiment});
}

}  // namespace segnav::models::experiments
