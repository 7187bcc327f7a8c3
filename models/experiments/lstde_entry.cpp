// `segnav experiment lstde`: the L-sTDE paper's Table 1 and an epsilon sweep (lstde_experiment.h).
#include "models/core/test_ledger.h"
#include "models/experiments/experiment.h"
#include "models/lstde/lstde_experiment.h"
#include "sims/task/episode.h"

namespace segnav::models::experiments {
namespace {

using Request = lstde::LstdeExperimentRequest;

const FieldTable<Request>& lstde_table() {
  static const auto t = FieldTable<Request>()
      .add("setting_i", &Request::setting_i, "setting I fact models, one per training seed").path("server")
      .add("setting_ii", &Request::setting_ii,
           "setting II counterfactual models (trained with --setting II), paired with setting I's")
      .path("server")
      .add("setting_iii", &Request::setting_iii, "setting III models (S and G randomly masked), one per seed")
      .path("server")
      .add("episodes_typical", &Request::episodes_typical, "typical-layout episodes (empty: generate on val)")
      .flag("--episodes").path("episodes")
      .add("episodes_atypical", &Request::episodes_atypical, "atypical-layout episodes (empty: generate on val-atypical)")
      .flag("--atypical-episodes").path("episodes")
      .add("episodes_misplaced", &Request::episodes_misplaced,
           "misplaced-goal episodes (empty: generate on val-atypical with --goal-placement atypical)")
      .flag("--misplaced-episodes").path("episodes")
      .add("episodes", &Request::episodes, "episodes to generate per split when no file is given", {1, 100000})
      .flag("--count")
      .choice("world", &Request::world, {"apartments", "houses"},
              "apartments (val, val-atypical, val-select) or houses (val-house, ...)")
      .add("splits", &Request::splits,
           "the splits to run: select (the world's selection split: the epsilon sweep runs there alone and chooses "
           "each form's epsilon), val, val-atypical, misplaced (the misplaced-goal episodes)")
      .add("epsilon", &Request::epsilon, "sTDE's threshold in Table 1", {0, 1000})
      .add("epsilons", &Request::epsilons, "the sweep's thresholds", {0, 1000})
      .add("stde_forms", &Request::stde_forms,
           "sTDE forms Table 1 and the sweep run: paper (a - s abar), released (a + s (a - abar), s capped at 0.8), "
           "layout (a - s (a - a_nolayout), s capped at 1; adds a row of a_nolayout)")
      .add("sample", &Request::sample, "the learned agents sample their actions instead of taking the most likely")
      .add("max_steps", &Request::max_steps,
           "steps before an episode ends (0: the task's 500; fewer: a quick check, not a result)", {0, 100000})
      .add("envs", &Request::envs, "environments run side by side", {1, 64})
      .add("threads", &Request::threads, "worker and torch threads", {1, 64})
      .add("device", &Request::device, "cpu | cuda[:N]");
  return t;
}

ExperimentPlan plan_lstde(const nlohmann::json& options, const OptionName& shown) {
  const auto r = read_request(lstde_table(), options, shown);
  ExperimentPlan plan;
  plan.output_name = r.world == "houses" ? "lstde_houses" : "lstde";
  plan.describe = r.world + ", splits " + nlohmann::json(r.splits).dump();
  plan.threads = r.threads;
  bool on_test = false;
  for (const auto& [key, file] : {std::pair{"episodes_typical", &r.episodes_typical},
                                  std::pair{"episodes_atypical", &r.episodes_atypical},
                                  std::pair{"episodes_misplaced", &r.episodes_misplaced}})
    if (!file->empty())
      on_test = read_option_file(key, shown, [&] { return touches_test_split(sim::task::read_episodes(*file).episodes); }) ||
                on_test;
  if (on_test)
    for (const auto* setting : {&r.setting_i, &r.setting_ii, &r.setting_iii})
      plan.test_checkpoints.insert(plan.test_checkpoints.end(), setting->begin(), setting->end());
  plan.run = [r](const Progress& progress) {
    auto result = lstde::run_lstde_experiment(r, progress);
    return output_of(std::move(result.json), std::move(result.markdown), std::move(result.tables));
  };
  const std::string world = r.world;
  plan.write_page = [world](const std::string& page, const std::string& markdown) {
    lstde::write_lstde_into_readme(page, markdown, world);
  };
  return plan;
}

}  // namespace

void register_lstde_experiment(ExperimentRegistry& registry) {
  registry.add({"lstde",
                "L-sTDE Table 1 (settings I/II/III x do zero/random; a, abar, sTDE) on val and val-atypical, and an "
                "epsilon sweep",
                "docs/results/lstde.md",
                lstde_table().schema(Request{}),
                plan_lstde});
}

}  // namespace segnav::models::experiments
