// `segnav experiment world` end to end on the shipped checkpoints and two episodes per split: every
// premise has its row in both worlds, the perception gap is the paired difference of the two
// GoalReacher runs it names, the layout rows pair the oracles over the same episodes, the page's
// section is replaced and nothing else, and a missing checkpoint or scene set is refused by name
// before anything runs.
#include "models/world/world_experiment.h"

#include <gtest/gtest.h>

#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <sstream>

#include "models/core/torch_runtime.h"
#include "sims/core/check.h"
#include "sims/task/intervals.h"
#include "tests/support/shipped_files.h"

namespace segnav::models::world {
namespace {

using test::shipped_checkpoint;

WorldExperimentRequest two_episodes() {
  WorldExperimentRequest r;
  r.episodes = 2;
  r.envs = 2;
  r.houses.segmenter = shipped_checkpoint("segmenter_house.pt");
  r.houses.goalreacher = shipped_checkpoint("goalreacher_house.pt");
  r.houses.prior_scenes = "train-house:2";
  r.apartments.segmenter = shipped_checkpoint("segmenter.pt");
  r.apartments.goalreacher = shipped_checkpoint("goalreacher.pt");
  r.apartments.prior_scenes = "train:2";
  r.objectgoal_config = std::string(SEGNAV_SOURCE_DIR) + "/models/configs/task_objectgoal_house.json";
  r.objectnav_config = std::string(SEGNAV_SOURCE_DIR) + "/models/configs/task_objectnav_house.json";
  return r;
}

std::string error_of(const WorldExperimentRequest& r) {
  try {
    run_world_experiment(r);
  } catch (const Error& e) {
    return e.what();
  }
  return "";
}

TEST(WorldExperiment, EveryPremiseHasItsRowAndTheGapsArePairedOverTheSameEpisodes) {
  configure_torch(2);
  const auto result = run_world_experiment(two_episodes());
  const auto& worlds = result.json["worlds"];
  ASSERT_EQ(worlds.size(), 2u);
  EXPECT_EQ(worlds[0]["world"], "houses");
  EXPECT_EQ(worlds[1]["world"], "apartments");
  for (const auto& w : worlds) {
    for (const char* run : {"objectgoal/spf", "objectgoal/rnn_gt", "objectgoal/rnn_predicted", "objectnav/spf-view",
                            "objectnav/explorer", "objectnav/layout-explorer", "objectnav/frontier-explorer",
                            "objectnav/layout-frontier-explorer", "misplaced/frontier-explorer",
                            "misplaced/layout-frontier-explorer"}) {
      ASSERT_TRUE(w["runs"].contains(run)) << w["world"] << " " << run;
      EXPECT_EQ(w["runs"][run]["episodes"].size(), 2u) << run;
    }
    for (const auto& e : w["runs"]["misplaced/explorer"]["episodes"])
      EXPECT_EQ(e["goal_placement"], "atypical") << "misplaced-goal episodes only";
    EXPECT_GT(w["segmenter"]["frames"].get<int>(), 0);
    // The perception gap is GT minus predicted over the same episodes.
    const auto gap = sim::task::paired_differences(w["runs"]["objectgoal/rnn_predicted"], w["runs"]["objectgoal/rnn_gt"]);
    EXPECT_EQ(result.json["premises"][w["world"].get<std::string>()]["perception_gap_sr"],
              gap["metrics"]["success"]["b_minus_a"]);
    EXPECT_TRUE(w["runs"]["objectgoal/rnn_predicted"]["goal_mask_iou"].is_number()) << "scored against the ground truth";
    EXPECT_FALSE(w["runs"]["objectgoal/rnn_gt"].contains("goal_mask_iou")) << "the GT run has no predicted masks";
  }
  for (const char* row : {"1. solvable", "2. perception", "3. perception costs", "RNN GT − RNN predicted", "4. layout",
                          "layout − layout-free", "typical − misplaced", "paper 49.1 → 31.2"})
    EXPECT_NE(result.markdown.find(row), std::string::npos) << row;

  // The page keeps everything outside its section.
  const auto page = std::filesystem::temp_directory_path() / ("world_page_" + std::to_string(::getpid()) + ".md");
  std::ofstream(page) << "# before\n<!-- segnav experiment world: begin -->\nold\n<!-- segnav experiment world: end -->\nafter\n";
  write_world_into_page(page.string(), result.markdown);
  std::stringstream written;
  written << std::ifstream(page).rdbuf();
  EXPECT_EQ(written.str().find("old"), std::string::npos);
  EXPECT_EQ(written.str().rfind("# before", 0), 0u);
  EXPECT_NE(written.str().find("after"), std::string::npos);
  EXPECT_NE(written.str().find("RNN GT − RNN predicted"), std::string::npos);
  std::filesystem::remove(page);
}

TEST(WorldExperiment, AMissingCheckpointOrSceneSetIsRefusedByName) {
  auto r = two_episodes();
  r.houses.goalreacher = "no/such/goalreacher.pt";
  EXPECT_NE(error_of(r).find("no/such/goalreacher.pt"), std::string::npos) << error_of(r);
  r = two_episodes();
  r.houses.atypical = "val-mansion";
  EXPECT_NE(error_of(r).find("val-mansion"), std::string::npos) << error_of(r);
  r = two_episodes();
  r.apartments.segmenter = "no/such/segmenter.pt";  // the second world's files are checked before the first runs
  EXPECT_NE(error_of(r).find("apartments: checkpoint no/such/segmenter.pt"), std::string::npos) << error_of(r);
  r = two_episodes();
  r.objectgoal_config = r.objectnav_config;
  EXPECT_NE(error_of(r).find("ObjectGoal task config expected"), std::string::npos) << error_of(r);
}

}  // namespace
}  // namespace segnav::models::world
