// `segnav experiment lstde` end to end on the shipped checkpoints and one episode per split (two on
// val-atypical, one of them misplaced): the tables it writes have the rows the request asks for,
// the numbers shared between rows are the same runs (setting II's a is setting I's; the sweep's a
// is setting III's), the layout form has a row per fact model after a row of a_z-bar, and the
// misplaced-goal table covers the misplaced episode alone.
#include "models/lstde/lstde_experiment.h"

#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <map>
#include <fstream>
#include <sstream>
#include <unistd.h>

#include "models/core/torch_runtime.h"
#include "models/lstde/lstde_config.h"
#include "sims/core/check.h"
#include "sims/env/evaluation.h"
#include "sims/task/episode.h"
#include "tests/support/shipped_files.h"

namespace segnav::models::lstde {
namespace {

using test::shipped_checkpoint;

int count_of(const std::string& text, const std::string& what) {
  int n = 0;
  for (auto at = text.find(what); at != std::string::npos; at = text.find(what, at + what.size())) ++n;
  return n;
}

TEST(LstdeExperiment, TablesHaveARowPerSettingInterventionAndFormAndShareTheirRuns) {
  configure_torch(2);
  LstdeExperimentRequest r;
  r.setting_i = {shipped_checkpoint("lstde_setting_i.pt")};
  r.setting_ii = {shipped_checkpoint("lstde_setting_ii.pt")};
  r.setting_iii = {shipped_checkpoint("lstde.pt")};
  r.episodes = 1;
  r.max_steps = 100;  // a successful episode ends well inside it; a failing one costs a fifth of 500
  // val-atypical: one episode whose goal stands where the layouts put it, one misplaced.
  const auto task = LstdeConfig::default_task();
  sim::env::DatasetRequest pick{"val-atypical", 1, 0, 2};
  pick.goal_placement = "typical";
  auto atypical = sim::env::generate_dataset(task, pick);
  pick.goal_placement = "atypical";
  atypical.episodes.push_back(sim::env::generate_dataset(task, pick).episodes.at(0));
  const auto atypical_file =
      std::filesystem::temp_directory_path() / ("segnav_lstde_atypical_" + std::to_string(::getpid()) + ".json.gz");
  sim::task::write_episodes(atypical, atypical_file.string());
  r.episodes_atypical = atypical_file.string();
  r.epsilons = {1, 2};
  r.stde_forms = {"released", "layout"};
  r.envs = 2;
  const auto result = run_lstde_experiment(r);
  std::filesystem::remove(atypical_file);

  const auto& md = result.markdown;
  EXPECT_EQ(count_of(md, "ObjectNav (100 steps, fewer than the task's 500: a quick check, not a result"), 1);
  EXPECT_EQ(result.json["max_steps"], 100);
  EXPECT_EQ(count_of(md, "**Table 1, val**"), 1);
  EXPECT_EQ(count_of(md, "**Table 1, val-atypical**"), 1);
  EXPECT_EQ(count_of(md, "**Table 1, val-atypical, misplaced goals**"), 1);
  EXPECT_EQ(count_of(md, "**Misplaced goals, val-atypical**"), 1) << "only the split that mixes both";
  EXPECT_EQ(count_of(md, "**epsilon sweep, "), 3);
  // The tables as data are the Markdown's: three Table 1s, the misplaced goals, three sweeps.
  ASSERT_EQ(result.tables.size(), 7u);
  EXPECT_EQ(result.tables[3].title, "Misplaced goals, val-atypical");
  const auto written = tables_from_markdown(md);
  ASSERT_EQ(written.size(), result.tables.size());
  for (std::size_t k = 0; k < written.size(); ++k) {
    EXPECT_EQ(written[k].title, result.tables[k].title);
    EXPECT_EQ(written[k].rows.size(), result.tables[k].rows.size()) << written[k].title;
  }
  for (const std::string setting : {"I", "II", "III"})
    for (const std::string how : {"zero", "random"})
      EXPECT_EQ(count_of(md, "| " + setting + " | " + how + " | released |"), 3 + 1)
          << setting << " " << how << ": Table 1 of each split, and the misplaced goals of val-atypical";
  // The layout form: one row per fact model (settings I and III; do and pi-bar do not change it),
  // after a row of a_z-bar.
  for (const std::string setting : {"I", "III"}) {
    EXPECT_EQ(count_of(md, "| " + setting + " | — | layout |"), 3 + 1) << setting;
    EXPECT_EQ(count_of(md, "| setting " + setting + ": a_z̄ (the fact model, w uniform) |"), 3) << setting;
  }
  EXPECT_EQ(count_of(md, "| II | — | layout |"), 0);
  EXPECT_EQ(count_of(md, " | paper | "), 0) << "a form that was not asked for";
  EXPECT_EQ(count_of(md, "| exploring oracle (the teacher) |"), 3);

  const auto& splits = result.json["splits"];
  ASSERT_EQ(splits.size(), 3u);
  EXPECT_NE(splits[2]["source"].get<std::string>().find("misplaced goals only"), std::string::npos);
  for (const auto& split : splits) {
    const auto& rows = split["rows"];
    // random, the follower, the exploring oracle; a_z-bar of settings I and III; released: 3
    // settings x 2 interventions; layout: settings I and III.
    ASSERT_EQ(rows.size(), 3u + 2u + 6u + 2u) << split["split"];
    auto fact_sr = [&](const std::string& setting) {
      for (const auto& row : rows)
        if (row.value("setting", "") == setting) return row["seeds"][0]["a"]["sr"].get<double>();
      ADD_FAILURE() << "no row of setting " << setting;
      return -1.0;
    };
    // Setting II pairs I's fact model with pi-bar: its rows name those files (the pairing, not the
    // cache that shares the run, is what the table rests on).
    for (const auto& row : rows) {
      if (row.value("setting", "") == "II") {
        EXPECT_EQ(row["fact"], nlohmann::json(r.setting_i)) << row.dump();
        EXPECT_EQ(row["counterfactual"], nlohmann::json(r.setting_ii)) << row.dump();
      }
      if (row.value("setting", "") == "III") EXPECT_EQ(row["fact"], nlohmann::json(r.setting_iii)) << row.dump();
    }
    for (const auto& row : rows)
      if (row.contains("seeds")) {
        EXPECT_EQ(row.contains("misplaced_goals"), split["split"] == "val-atypical") << split["split"];
        if (row.contains("misplaced_goals")) {
          EXPECT_EQ(row["misplaced_goals"]["episodes"], 1);
          EXPECT_EQ(row["misplaced_goals"]["stde_minus_a"]["sr"]["episodes"], 1) << "paired over that episode only";
        }
        ASSERT_EQ(row["seeds"].size(), 1u);
      }
    ASSERT_EQ(split["epsilon_sweep"].size(), 4u) << "2 forms x 2 epsilons";
    for (const auto& point : split["epsilon_sweep"])
      EXPECT_NEAR(point["stde"]["sr"].get<double>() - point["stde_minus_a_sr"]["mean"].get<double>(),
                  fact_sr("III"), 1e-9)
          << "the sweep's a is setting III's";
  }
  // val-atypical's two episodes: its SRs are one typical and one misplaced episode's successes, so
  // each whole-split SR times 2, less the misplaced episode's own (the misplaced-goal columns),
  // leaves the typical episode's outcome: exactly 0 or 1.
  const auto is_outcome = [](double v) { return std::abs(v) < 1e-9 || std::abs(v - 1) < 1e-9; };
  int checked = 0;
  for (const auto& row : splits[1]["rows"]) {
    if (!row.contains("misplaced_goals")) continue;
    const auto& seed = row["seeds"][0];
    ASSERT_EQ(seed["stde"]["episodes"], 2);
    for (const auto& [cell, misplaced] : {std::pair<const char*, const char*>{"a", "a_sr"}, {"abar", "abar_sr"}, {"stde", "stde_sr"}}) {
      const double own = row["misplaced_goals"][misplaced].get<double>();
      EXPECT_TRUE(is_outcome(own)) << row.dump();
      EXPECT_TRUE(is_outcome(2 * seed[cell]["sr"].get<double>() - own)) << cell << ": " << row.dump();
    }
    ++checked;
  }
  EXPECT_GE(checked, 3) << "settings I, II and III at least";
}

// --splits: only the splits asked for run, and a name that is none of them is an error before any
// episode runs.
TEST(LstdeExperiment, OnlyTheSplitsAskedForRun) {
  configure_torch(2);
  LstdeExperimentRequest r;
  r.setting_i = {shipped_checkpoint("lstde_setting_i.pt")};
  r.episodes = 1;
  r.max_steps = 100;  // a successful episode ends well inside it; a failing one costs a fifth of 500
  r.epsilons = {2};
  r.stde_forms = {"released"};
  r.envs = 1;
  r.splits = {"val-atypical"};
  const auto result = run_lstde_experiment(r);
  ASSERT_EQ(result.json["splits"].size(), 1u);
  EXPECT_EQ(result.json["splits"][0]["split"], "val-atypical");
  EXPECT_EQ(count_of(result.markdown, "**Table 1, "), 1);
  EXPECT_EQ(count_of(result.markdown, "**Table 1, val-atypical**"), 1);

  r.splits = {"val", "atypical"};
  try {
    run_lstde_experiment(r);
    ADD_FAILURE() << "an unknown split ran";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("unknown split 'atypical'"), std::string::npos) << e.what();
  }
}

// With the selection split, the sweep runs there alone and each form's Table 1 threshold is the
// one with the highest sTDE SR on it (the larger on a tie); the reported split runs no sweep. The
// world names the scene sets; an unknown world is an error before any episode runs.
TEST(LstdeExperiment, TheSelectionSplitChoosesEachFormsEpsilon) {
  configure_torch(2);
  LstdeExperimentRequest r;
  r.setting_iii = {shipped_checkpoint("lstde.pt")};
  r.episodes = 1;
  r.max_steps = 100;  // a successful episode ends well inside it; a failing one costs a fifth of 500
  r.epsilons = {1, 4};
  r.stde_forms = {"paper", "released"};
  r.envs = 1;
  r.splits = {"val", "select"};
  const auto result = run_lstde_experiment(r);
  const auto& md = result.markdown;
  EXPECT_EQ(count_of(md, "**epsilon sweep, val-select, the selection split**"), 1);
  EXPECT_EQ(count_of(md, "**epsilon sweep, "), 1) << "no sweep on the reported split";
  EXPECT_EQ(count_of(md, "**Table 1, val-select"), 0);
  const auto& splits = result.json["splits"];
  ASSERT_EQ(splits.size(), 2u);
  EXPECT_EQ(splits[0]["split"], "val-select") << "the selection split runs first";
  std::map<std::string, double> best, chosen;
  for (const auto& point : splits[0]["epsilon_sweep"]) {
    const auto form = point["form"].get<std::string>();
    const double sr = point["stde"]["sr"].get<double>();
    if (!best.count(form) || sr >= best[form]) best[form] = sr, chosen[form] = point["epsilon"].get<double>();  // later = larger
  }
  for (const std::string form : {"paper", "released"})
    EXPECT_EQ(result.json["chosen_epsilon"][form].get<double>(), chosen[form]) << form;
  const std::string form = best["released"] > best["paper"] ? "released" : "paper";
  EXPECT_EQ(result.json["chosen_form"], form);
  std::ostringstream caption;
  caption << form << " form, epsilon " << chosen[form] << ").";
  EXPECT_EQ(count_of(md, caption.str()), 1) << md;
  const std::string other = form == "paper" ? "released" : "paper";
  EXPECT_EQ(count_of(md, "| III | zero | " + other + " |"), 0) << "Table 1 reports the chosen form only";
  EXPECT_EQ(count_of(md, "| III | zero | " + form + " |"), 1);

  r.world = "castles";
  try {
    run_lstde_experiment(r);
    ADD_FAILURE() << "an unknown world ran";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("unknown world 'castles'"), std::string::npos) << e.what();
  }
}

TEST(LstdeExperiment, TheReadmeSectionIsReplacedAndTheRestKept) {
  const auto path = std::filesystem::temp_directory_path() / ("segnav_lstde_readme_" + std::to_string(::getpid()) + ".md");
  std::ofstream(path) << "before\n<!-- segnav experiment lstde: begin -->\nold\n<!-- segnav experiment lstde: end -->\nafter\n";
  write_lstde_into_readme(path.string(), "new table\n");
  std::stringstream text;
  text << std::ifstream(path).rdbuf();
  EXPECT_NE(text.str().find("before"), std::string::npos);
  EXPECT_NE(text.str().find("new table"), std::string::npos);
  EXPECT_EQ(text.str().find("old"), std::string::npos);
  EXPECT_NE(text.str().find("after"), std::string::npos);
  std::filesystem::remove(path);
}

}  // namespace
}  // namespace segnav::models::lstde
