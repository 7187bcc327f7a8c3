// `segnav experiment segdt` end to end on the shipped checkpoints and two val episodes: Table 1
// has the online phase's start and end as rows of their own after SegDT's, each naming its file
// and carrying its own run's numbers, with the paired difference the table is read for; without
// the online phase's end neither row is there.
#include "models/segdt/segdt_experiment.h"

#include <gtest/gtest.h>

#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include "models/core/torch_runtime.h"
#include "models/segdt/segdt_agent.h"
#include "sims/env/evaluation.h"
#include "sims/task/task_config.h"
#include "tests/support/shipped_files.h"

namespace segnav::models::segdt {
namespace {

using test::shipped_checkpoint;

SegDTExperimentRequest two_episodes() {
  SegDTExperimentRequest r;
  r.episodes = 2;
  r.envs = 2;
  r.segdt = shipped_checkpoint("segdt.pt");
  r.segdt_offline = shipped_checkpoint("segdt_offline.pt");
  r.segdt_online = shipped_checkpoint("segdt_online.pt");
  r.segdt_spf = "";  // Table 3 is not what this test reads
  r.segdt_rnn_table3 = "";
  r.goalreacher = shipped_checkpoint("goalreacher.pt");
  r.segmenter = shipped_checkpoint("segmenter.pt");
  return r;
}

std::vector<std::string> table1_names(const nlohmann::json& result) {
  std::vector<std::string> names;
  for (const auto& row : result["tables"].at(0)["rows"]) names.push_back(row["name"]);
  return names;
}

const nlohmann::json& run_named(const nlohmann::json& result, const std::string& name) {
  for (const auto& run : result["runs"])
    if (run["name"] == name) return run;
  throw std::runtime_error("no run named " + name);
}

const std::vector<std::string> kSegDTRows = {"Random", "Shortest-path follower", "RNN with GT segmentation",
                                             "SegDT with GT segmentation", "RNN with predicted segmentation",
                                             "SegDT with predicted segmentation",
                                             "RNN with predicted segmentation, sampled actions",
                                             "SegDT with predicted segmentation, sampled actions"};
const std::string kOfflineRow = "SegDT offline phase only (the online phase's start), predicted segmentation";
const std::string kOnlineRow = "SegDT after the online phase, predicted segmentation";

TEST(SegDTExperiment, TableOneHasTheOnlinePhasesStartAndEndAsRowsOfTheirOwn) {
  configure_torch(2);
  const auto r = two_episodes();
  const auto result = run_segdt_experiment(r);
  auto expected = kSegDTRows;
  expected.insert(expected.end(), {kOfflineRow, kOnlineRow});
  EXPECT_EQ(table1_names(result.json), expected);
  const auto& rows = result.json["tables"][0]["rows"];
  EXPECT_EQ(rows[8]["checkpoints"], r.segdt_offline);
  EXPECT_EQ(rows[9]["checkpoints"], r.segdt_online);
  EXPECT_EQ(rows[5]["checkpoints"], r.segdt);
  EXPECT_EQ(rows[7]["checkpoints"], r.segdt);
  // Each row's SR and SPL are its own file's: computed again here, apart from the experiment, by
  // evaluating that file on its own masks on the same episodes.
  sim::env::EvaluationConfig ec;
  ec.task = sim::task::TaskConfig::objectgoal();
  ec.task.rgb = true;
  ec.envs = r.envs;
  ec.threads = r.threads;
  const auto episodes = sim::env::generate_dataset(ec.task, {"val", r.episodes, 0, r.threads, r.balanced}).episodes;
  for (int k : {5, 7, 8, 9}) {
    // Row 7 samples its actions (the registry's SegDT agent draws with seed 1).
    SegDTAgent agent(rows[k]["checkpoints"].get<std::string>(), "cpu", "predicted", k == 7, 1);
    const auto again = sim::env::evaluate(ec, episodes, agent);
    ASSERT_EQ(again.outcomes.size(), 2u);
    EXPECT_DOUBLE_EQ(rows[k]["cells"][0]["ours"]["mean"].get<double>(), again.summary.mean.success) << rows[k]["name"];
    EXPECT_NEAR(run_named(result.json, rows[k]["name"])["metrics"]["spl"]["mean"].get<double>(), again.summary.mean.spl, 1e-6)
        << rows[k]["name"];
  }
  EXPECT_EQ(result.json["checkpoints"]["segdt_online"], r.segdt_online);
  EXPECT_EQ(result.json["checkpoints"]["segdt_offline"], r.segdt_offline);
  const auto& md = result.markdown;
  // The shipped SegDT's rows say which phases made it (segdt.pt: the longer offline phase).
  EXPECT_EQ(result.json["segdt_phases"], "offline phase only, 10200 steps");
  EXPECT_NE(md.find("| SegDT with predicted segmentation (offline phase only, 10200 steps) | "), std::string::npos);
  EXPECT_NE(md.find("| " + kOfflineRow + " | "), std::string::npos);
  EXPECT_NE(md.find("| " + kOnlineRow + " | "), std::string::npos);
  EXPECT_NE(md.find("What the online phase adds to its start (`" + r.segdt_online + "` minus `" + r.segdt_offline + "`)"),
            std::string::npos);
  EXPECT_NE(md.find("`" + r.segdt + "` minus `" + r.segdt_online + "`, on their own masks"), std::string::npos)
      << "the shipped SegDT is not the online phase's end, so the table says what it adds to it";
}

TEST(SegDTExperiment, WithoutTheOnlinePhasesEndTableOneHasNeitherPhaseRow) {
  configure_torch(2);
  auto r = two_episodes();
  r.episodes = 1;
  r.segdt_online = "";
  const auto result = run_segdt_experiment(r);
  EXPECT_EQ(table1_names(result.json), kSegDTRows);
  EXPECT_EQ(result.json["checkpoints"]["segdt_offline"], "");
  EXPECT_EQ(result.markdown.find("What the online phase adds"), std::string::npos);
  EXPECT_EQ(result.markdown.find(kOfflineRow), std::string::npos);
}

// The house world ships the two-phase model as SegDT, so the online phase's end is the shipped
// file: its row is the shipped row's run (the same episodes, the same numbers), not a second one.
TEST(SegDTExperiment, WhenTheShippedFileIsTheOnlinePhasesEndItsRowRepeatsTheShippedRun) {
  configure_torch(2);
  auto r = two_episodes();
  r.episodes = 1;
  r.segdt_online = r.segdt;
  const auto result = run_segdt_experiment(r);
  auto expected = kSegDTRows;
  expected.insert(expected.end(), {kOfflineRow, kOnlineRow});
  EXPECT_EQ(table1_names(result.json), expected);
  const auto& shipped = run_named(result.json, "SegDT with predicted segmentation");
  const auto& online = run_named(result.json, kOnlineRow);
  EXPECT_EQ(online["metrics"], shipped["metrics"]);
  EXPECT_NE(result.markdown.find("What the online phase adds to its start (`" + r.segdt + "` minus `"), std::string::npos);
  EXPECT_EQ(result.markdown.find("`" + r.segdt + "` minus `" + r.segdt + "`"), std::string::npos)
      << "no difference of a file with itself";
}

// With a stop confidence of 1 the learned stop is off (pick_actions: even a saturated softmax's
// 1.0 does not pass), so every RNN and SegDT row runs its episode to the step limit and fails,
// the follower and the random agent are as before, and the tables say so and go to README's own
// section.
TEST(SegDTExperiment, TheStopConfidenceReachesEveryLearnedRowAndHasItsOwnReadmeSection) {
  configure_torch(2);
  auto r = two_episodes();
  r.episodes = 1;
  r.segdt_online = "";
  r.stop_confidence = 1.f;
  const auto result = run_segdt_experiment(r);
  EXPECT_EQ(result.json["stop_confidence"], 1.0);
  const int limit = sim::task::TaskConfig::objectgoal().max_steps;
  for (const auto& run : result.json["runs"]) {
    const std::string name = run["name"];
    if (name == "Random" || name == "Shortest-path follower") continue;
    EXPECT_EQ(run["metrics"]["mean_steps"], limit) << name;
    EXPECT_EQ(run["metrics"]["sr"]["mean"], 0.0) << name;
  }
  EXPECT_EQ(run_named(result.json, "Shortest-path follower")["metrics"]["sr"]["mean"], 1.0);
  EXPECT_NE(result.markdown.find("Produced by `segnav experiment segdt --stop-confidence 1` on 1 ObjectGoal episodes"),
            std::string::npos)
      << result.markdown.substr(0, 300);
  EXPECT_NE(result.markdown.find("the RNN and SegDT stop only when stop's probability is at least 1."), std::string::npos);

  const auto readme = std::filesystem::temp_directory_path() / ("segnav_segdt_readme_" + std::to_string(::getpid()) + ".md");
  std::ofstream(readme) << "<!-- segnav experiment segdt: begin -->\nargmax\n<!-- segnav experiment segdt: end -->\n"
                        << "<!-- segnav experiment segdt --stop-confidence: begin -->\nold\n"
                        << "<!-- segnav experiment segdt --stop-confidence: end -->\n";
  write_into_readme(readme.string(), "new\n", true);
  std::stringstream text;
  text << std::ifstream(readme).rdbuf();
  std::filesystem::remove(readme);
  EXPECT_NE(text.str().find("argmax"), std::string::npos) << "the argmax section stays";
  EXPECT_NE(text.str().find("stop-confidence: begin -->\nnew\n"), std::string::npos) << text.str();
  EXPECT_EQ(text.str().find("old"), std::string::npos);
}

// The shipped SegDT on its own masks keeps, for each episode it ended by stopping, what it saw
// at that step; an episode that ran out of steps has no record, and on ground-truth masks the
// record holds the step and the stop's probability only.
TEST(SegDTAgent, EveryEpisodeItEndsByStoppingRecordsWhatItSawWhenItStopped) {
  configure_torch(2);
  sim::env::EvaluationConfig ec;
  ec.task = sim::task::TaskConfig::objectgoal();
  ec.task.rgb = true;
  ec.envs = 2;
  ec.threads = 2;
  sim::env::DatasetRequest request;
  request.scenes = "val:2";
  request.count = 6;
  const auto episodes = sim::env::generate_dataset(ec.task, request).episodes;
  SegDTAgent own(shipped_checkpoint("segdt.pt"), "cpu", "predicted");
  const auto run = sim::env::evaluate(ec, episodes, own);
  int stopped = 0;
  for (const auto& o : run.outcomes) {
    const auto record = own.stop_record(o.scene_id, o.episode_id);
    if (o.steps >= ec.task.max_steps) {
      EXPECT_TRUE(record.is_null()) << o.episode_id << ": ran out of steps";
      continue;
    }
    ++stopped;
    ASSERT_FALSE(record.is_null()) << o.episode_id << " ended after " << o.steps << " steps";
    EXPECT_EQ(record["step"], o.steps);
    EXPECT_GT(record["stop_probability"].get<double>(), 0.0);
    EXPECT_LE(record["stop_probability"].get<double>(), 1.0);
    for (const char* mask : {"predicted", "ground_truth"}) {
      const auto& m = record[mask];
      EXPECT_GE(m["area"].get<double>(), 0.0);
      EXPECT_LE(m["area"].get<double>(), 1.0);
      EXPECT_EQ(m["mean_depth"].is_null(), m["area"] == 0.0) << mask;
      if (!m["mean_depth"].is_null()) EXPECT_LE(m["min_depth"].get<double>(), m["mean_depth"].get<double>() + 1e-6);
    }
    const bool both_empty = record["predicted"]["area"] == 0.0 && record["ground_truth"]["area"] == 0.0;
    EXPECT_EQ(record["iou"] == -1.0, both_empty) << record.dump();
  }
  EXPECT_GT(stopped, 0) << "the shipped SegDT stops in some of six val episodes";
  EXPECT_TRUE(own.stop_record("no such scene", "0").is_null());

  SegDTAgent truth(shipped_checkpoint("segdt.pt"), "cpu", "ground_truth");
  const auto truth_run = sim::env::evaluate(ec, episodes, truth);
  for (const auto& o : truth_run.outcomes) {
    const auto record = truth.stop_record(o.scene_id, o.episode_id);
    if (record.is_null()) continue;
    EXPECT_EQ(record["step"], o.steps);
    EXPECT_FALSE(record.contains("predicted"));
    EXPECT_FALSE(record.contains("iou"));
  }
}

}  // namespace
}  // namespace segnav::models::segdt
