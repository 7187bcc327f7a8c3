// `segnav experiment lstde`: the L-sTDE paper's Table 1 in this world. For each counterfactual
// setting (I: the fact model; II: the fact model with a separately trained pi-bar; III: one model
// trained with S and G randomly masked) and each intervention do in {zero, random}, navigating
// with a, with a-bar and with sTDE(a), SR / SPL / DTS as mean +- std over the training seeds
// given, on typical (`val`) and atypical (`val-atypical`) layouts and on val-atypical's misplaced
// goals alone; the random agent and the
// shortest-path follower as floor and ceiling; sTDE - a per episode with a 95 % interval; and a
// sweep of epsilon for each sTDE form. Torch-free interface.
#pragma once

#include <functional>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "models/core/result_tables.h"

namespace segnav::models::lstde {

struct LstdeExperimentRequest {
  // Checkpoints, one per training seed: setting I fact models; setting II counterfactual models
  // pi-bar, paired in order with setting I's; setting III models. An empty list skips its rows.
  std::vector<std::string> setting_i, setting_ii, setting_iii;
  // Episode files; empty: generate `episodes` ObjectNav episodes on val / val-atypical / val-atypical
  // keeping misplaced goals only (procgen.h goal_placement: the episodes where the layout
  // misleads), seed 0, equal numbers per goal category.
  std::string episodes_typical, episodes_atypical, episodes_misplaced;
  // "apartments" (val, val-atypical, val-select) or "houses" (val-house, val-house-atypical,
  // val-house-select): the scene sets the splits generate their episodes on.
  std::string world = "apartments";
  // The splits to run, of "select", "val", "val-atypical", "misplaced"; the tables keep that order.
  // With "select" (the world's selection split, which no result reports) the epsilon sweep runs
  // there alone: each form's epsilon is the one with the highest sTDE SR on it (the larger on a
  // tie), and Table 1 reports the form whose chosen epsilon scores highest (the first on a tie);
  // without it, every split runs the sweep and Table 1 uses `epsilon` with every form.
  std::vector<std::string> splits{"val", "val-atypical", "misplaced"};
  int episodes = 200;
  double epsilon = 2.0;                          // Table 1's threshold
  std::vector<double> epsilons{0.5, 1, 2, 4, 8};  // the sweep (setting III, do = zero; first seed)
  // sTDE forms (lstde_agent.h: paper | released): Table 1's rows and the sweep run each.
  std::vector<std::string> stde_forms{"paper", "released"};
  bool sample = false;  // the learned agents sample their actions (LstdeAgentOptions::sample); false: the most likely
  // Steps before an episode ends; 0: the task's (500, as Habitat ObjectNav). Fewer make a quick
  // check of the tables, not a result; the page says so.
  int max_steps = 0;
  int envs = 8;
  int threads = 2;
  std::string device = "cpu";
};

struct LstdeExperimentResult {
  nlohmann::json json;   // every run with its numbers and inputs
  std::string markdown;  // Table 1 per split and the epsilon sweep
  std::vector<ResultTable> tables;  // the Markdown's tables as data
};

LstdeExperimentResult run_lstde_experiment(const LstdeExperimentRequest& request,
                                           const std::function<void(const std::string&)>& progress = {});

// Replaces the "experiment lstde" section (apartments) or "experiment lstde houses" of the file at
// `path` (docs/results/lstde.md by default; sims/core/marked_section.h) with `markdown`.
void write_lstde_into_readme(const std::string& path, const std::string& markdown,
                             const std::string& world = "apartments");

}  // namespace segnav::models::lstde
