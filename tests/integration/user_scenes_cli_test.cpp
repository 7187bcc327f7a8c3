// A researcher's own scenes through the real segnav executable: a folder of scene files to
// episodes and an eval, an episode file with an unreachable goal (episodes check, eval), the task
// taken from the file, a checkpoint's camera enforced, a Z-up scan's floor check, and a scene
// without a floor refused by name.
#include <gtest/gtest.h>
#include <unistd.h>

#include <filesystem>
#include <nlohmann/json.hpp>
#include <random>
#include <string>

#include "sims/scene/scene_io.h"
#include "sims/task/episode.h"
#include "tests/support/process.h"
#include "tests/unit/sims/nav_test_scenes.h"

namespace {

using segnav::test::run;
using segnav::test::segnav_binary;
namespace fs = std::filesystem;
namespace sim = segnav::sim;

class UserScenesCliTest : public ::testing::Test {
 protected:
  void SetUp() override {
    std::random_device rd;
    dir_ = fs::temp_directory_path() / ("segnav_user_cli_" + std::to_string(::getpid()) + "_" + std::to_string(rd()));
    fs::create_directories(dir_ / "scenes");
  }
  void TearDown() override { fs::remove_all(dir_); }
  std::string path(const std::string& name) const { return (dir_ / name).string(); }
  // Runs segnav with `args`; returns stdout and stderr together.
  std::string segnav(const std::string& args, int& exit_status) const {
    int status = 0;
    const auto out = run(segnav_binary() + " " + args, status, true);
    exit_status = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
    return out;
  }
  fs::path dir_;
};

TEST_F(UserScenesCliTest, AFolderOfSceneFilesGivesEpisodesThatCheckAndEvaluate) {
  int status = 0;
  for (const char* seed : {"5", "6"}) {
    segnav(std::string("scene generate --seed ") + seed + " --rooms 2 --out " + path("scenes/home_") + seed + ".glb", status);
    ASSERT_EQ(status, 0);
  }
  auto out = segnav("episodes generate --task objectgoal --scenes " + path("scenes") + " --scene-dir " + path("scenes") +
                        " --count 6 --out " + path("mine.json.gz"),
                    status);
  ASSERT_EQ(status, 0) << out;
  const auto dataset = sim::task::read_episodes(path("mine.json.gz"));
  ASSERT_EQ(dataset.episodes.size(), 6u);
  for (const auto& e : dataset.episodes) EXPECT_TRUE(e.scene_id == "home_5.glb" || e.scene_id == "home_6.glb") << e.scene_id;

  out = segnav("episodes check " + path("mine.json.gz") + " --scene-dir " + path("scenes"), status);
  EXPECT_EQ(status, 0) << out;
  EXPECT_NE(out.find("no problem found"), std::string::npos) << out;
  // Without the folder the ids do not resolve: one line per scene, and status 2.
  out = segnav("episodes check " + path("mine.json.gz"), status);
  EXPECT_EQ(status, 2) << out;
  EXPECT_NE(out.find("scene home_5.glb"), std::string::npos) << out;

  // The task comes from the file: no --task needed, a conflicting one refused.
  out = segnav("eval --agent spf --episodes " + path("mine.json.gz") + " --scene-dir " + path("scenes") + " --json", status);
  ASSERT_EQ(status, 0) << out;
  const auto json = nlohmann::json::parse(out.substr(out.find('{')));
  EXPECT_EQ(json["task"], "objectgoal");
  EXPECT_EQ(json["overall"]["episodes"], 6);
  EXPECT_GT(json["overall"]["success"].get<double>(), 0.5);
  out = segnav("eval --agent spf --task pointgoal --episodes " + path("mine.json.gz") + " --scene-dir " + path("scenes"), status);
  EXPECT_EQ(status, 2) << out;
  EXPECT_NE(out.find("--task pointgoal conflicts with"), std::string::npos) << out;

  // A GoalReacher checkpoint brings its camera; another width is refused, not resized.
  const std::string ckpt = std::string(SEGNAV_SOURCE_DIR) + "/models/checkpoints/goalreacher.pt";
  out = segnav("eval --agent goalreacher --ckpt " + ckpt + " --width 96 --episodes " + path("mine.json.gz") +
                   " --scene-dir " + path("scenes"),
               status);
  EXPECT_EQ(status, 2) << out;
  EXPECT_NE(out.find("differs from the camera"), std::string::npos) << out;
}

TEST_F(UserScenesCliTest, AnUnreachableGoalIsReportedByIdAndCountedAsAFlaggedFailure) {
  sim::export_glb(sim::nav::test::two_rooms(0.f), path("scenes/closed.glb"));  // no door
  sim::task::EpisodeDataset dataset;
  sim::task::Episode e;
  e.scene_id = "closed.glb";
  e.start_position = {1.f, 0.f, 2.5f};
  e.goals.push_back({});
  e.goals[0].position = {3.f, 0.f, 2.5f};
  e.episode_id = "same_room";
  dataset.episodes.push_back(e);
  e.goals[0].position = {8.f, 0.f, 2.5f};
  e.episode_id = "behind_the_wall";
  dataset.episodes.push_back(e);
  sim::task::write_episodes(dataset, path("hand.json"));

  int status = 0;
  auto out = segnav("episodes check " + path("hand.json") + " --scene-dir " + path("scenes"), status);
  EXPECT_EQ(status, 2) << out;
  EXPECT_NE(out.find("episode behind_the_wall (scene closed.glb): the goal cannot be reached"), std::string::npos) << out;
  EXPECT_EQ(out.find("episode same_room"), std::string::npos) << out;

  // A Habitat-style file without segnav's task record is PointGoal by its episodes.
  out = segnav("eval --agent spf --episodes " + path("hand.json") + " --scene-dir " + path("scenes") + " --json", status);
  ASSERT_EQ(status, 0) << out;
  EXPECT_NE(out.find("warning: " + path("hand.json") + ": episode behind_the_wall"), std::string::npos) << out;
  const auto json = nlohmann::json::parse(out.substr(out.find("{\"")));
  EXPECT_EQ(json["task"], "pointgoal");
  EXPECT_EQ(json["overall"]["unreachable"], 1);
  EXPECT_TRUE(json["overall"]["spl"].is_number()) << json["overall"].dump();
  EXPECT_TRUE(json["overall"]["dts"].is_number()) << json["overall"].dump();
  EXPECT_NEAR(json["overall"]["success"].get<double>(), 0.5, 1e-6);
  for (const auto& episode : json["episodes"])
    EXPECT_EQ(episode.value("unreachable", false), episode["episode_id"] == "behind_the_wall") << episode.dump();
}

TEST_F(UserScenesCliTest, SceneInfoReportsTheUpAxisAndWarnsWhenNoFloorIsFound) {
  sim::Scene scan = sim::nav::test::two_rooms();
  for (auto& p : scan.positions) p = Eigen::Vector3f(p.x(), -p.z(), p.y());  // a Z-up file
  sim::export_glb(scan, path("scenes/scan.glb"));
  int status = 0;
  auto out = segnav("scene info " + path("scenes/scan.glb"), status);
  EXPECT_EQ(status, 0) << out;
  EXPECT_NE(out.find("warning: " + path("scenes/scan.glb") + ": no floor found under the chosen up axis"), std::string::npos)
      << out;
  EXPECT_NE(out.find("--up z"), std::string::npos) << out;
  out = segnav("scene info " + path("scenes/scan.glb") + " --up z", status);
  EXPECT_EQ(status, 0) << out;
  EXPECT_EQ(out.find("no floor found"), std::string::npos) << out;
  EXPECT_NE(out.find("orientation: up +Z, front +Y (from --up)"), std::string::npos) << out;

  // A scene with nothing to stand on is refused by episode generation, naming it.
  sim::Scene floating;
  floating.name = "floating";
  const int chair = floating.add_instance({"chair", sim::category::kChair, -1, {}});
  floating.add_box(chair, {0, 1.5f, 0}, {0.3f, 0.3f, 0.3f}, 0.f, {0.5f, 0.5f, 0.5f});
  sim::export_glb(floating, path("scenes/floating.glb"));
  out = segnav("episodes generate --scenes " + path("scenes/floating.glb") + " --count 2 --out " + path("f.json.gz"), status);
  EXPECT_EQ(status, 2) << out;
  EXPECT_NE(out.find("scene " + path("scenes/floating.glb") + " refused: no navigable area"), std::string::npos) << out;
  EXPECT_FALSE(fs::exists(path("f.json.gz")));
}

}  // namespace
