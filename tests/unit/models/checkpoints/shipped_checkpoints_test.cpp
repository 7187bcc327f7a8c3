// The shipped reference checkpoints load and still do their job: each is evaluated on the same 20
// generated val episodes and must stay above a floor derived from its card's val result (a broken
// load path, a silent format change or a changed observation falls through it).
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <set>
#include <string>

#include "models/core/torch_runtime.h"
#include "models/rl/trainer.h"
#include "models/seg/segmenter_trainer.h"
#include "models/lstde/lstde_agent.h"
#include "models/lstde/lstde_config.h"
#include "models/sac/sac_evaluation.h"
#include "models/segdt/segdt_agent.h"
#include "sims/dataset/segmentation_data.h"
#include "sims/env/evaluation.h"

namespace segnav::models {
namespace {

const std::string kCheckpoints = std::string(SEGNAV_SOURCE_DIR) + "/models/checkpoints/";

// The floor of a per-episode score in [0, 1] (success, SPL, SoftSPL) on `n` episodes, for a file
// whose card reports a mean of `card` over ~200 episodes: the card's mean less three standard
// errors of an n-episode mean. A score in [0, 1] with mean m has a variance of at most m (1 - m)
// (Bhatia-Davis), so a file that still does what its card says falls below it in fewer than about
// 1 in 700 draws of the episodes, while a file that fails every episode always does.
double floor_of(double card, int n = 20) { return card - 3.0 * std::sqrt(card * (1.0 - card) / n); }

// models/checkpoints/manifest.json names every shipped file once, with a card that exists, and
// each floor test it names is one of this file's tests.
TEST(ShippedManifest, NamesEveryShippedFileWithItsCardAndFloorTest) {
  std::ifstream in(kCheckpoints + "manifest.json");
  ASSERT_TRUE(in.good());
  const auto doc = nlohmann::json::parse(in);
  std::ifstream self(std::string(SEGNAV_SOURCE_DIR) + "/tests/unit/models/checkpoints/shipped_checkpoints_test.cpp");
  const std::string source((std::istreambuf_iterator<char>(self)), std::istreambuf_iterator<char>());
  std::set<std::string> listed;
  for (const auto& e : doc["files"]) {
    const auto file = e["file"].get<std::string>();
    EXPECT_TRUE(listed.insert(file).second) << file << " is listed twice";
    EXPECT_TRUE(std::filesystem::exists(kCheckpoints + file)) << file;
    EXPECT_TRUE(std::filesystem::exists(kCheckpoints + e["card"].get<std::string>())) << file << "'s card";
    const auto role = e["role"].get<std::string>();
    EXPECT_TRUE(role == "reference" || role == "table-row" || role == "seed") << file << ": " << role;
    if (role == "seed") EXPECT_TRUE(std::filesystem::exists(kCheckpoints + e["seed_of"].get<std::string>())) << file;
    // Its test ledger (models/core/test_ledger.h): every record dated and sourced, shown on the card.
    if (e.contains("test_ledger")) {
      for (const auto& r : e["test_ledger"])
        EXPECT_TRUE(r.contains("date") && r.contains("command") && r.contains("commit")) << file << ": " << r.dump();
      std::ifstream card(kCheckpoints + e["card"].get<std::string>());
      const std::string text((std::istreambuf_iterator<char>(card)), std::istreambuf_iterator<char>());
      EXPECT_NE(text.find("<!-- segnav test ledger: begin -->\n**Test ledger**"), std::string::npos) << file << "'s card";
    }
    if (e["floor_test"].is_string()) {
      const auto test = e["floor_test"].get<std::string>();
      const auto dot = test.find('.');
      ASSERT_NE(dot, std::string::npos) << test;
      EXPECT_NE(source.find(test.substr(0, dot) + ", " + test.substr(dot + 1) + ")"), std::string::npos)
          << file << ": no test " << test;
    }
  }
  for (const auto& entry : std::filesystem::directory_iterator(kCheckpoints))
    if (entry.path().extension() == ".pt") EXPECT_TRUE(listed.count(entry.path().filename().string())) << entry.path();
}

// 20 generated ObjectGoal episodes (seed 7) on `Scenes`, shared by a suite's tests; with
// ViewPointsSeeGoal, the house task (view points must see their object).
template <const char* Scenes, bool ViewPointsSeeGoal>
class TwentyEpisodes : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    configure_torch(2);
    config_ = new sim::env::EvaluationConfig;
    config_->task = sim::task::TaskConfig::objectgoal();
    config_->task.view_points_see_goal = ViewPointsSeeGoal;
    config_->envs = 4;
    config_->threads = 2;
    episodes_ = new std::vector<sim::task::Episode>(
        sim::env::generate_dataset(config_->task, {Scenes, 20, 7, 2}).episodes);
  }
  static void TearDownTestSuite() {
    delete config_;
    delete episodes_;
  }
  static sim::env::EvaluationConfig* config_;
  static std::vector<sim::task::Episode>* episodes_;
};
template <const char* Scenes, bool ViewPointsSeeGoal>
sim::env::EvaluationConfig* TwentyEpisodes<Scenes, ViewPointsSeeGoal>::config_ = nullptr;
template <const char* Scenes, bool ViewPointsSeeGoal>
std::vector<sim::task::Episode>* TwentyEpisodes<Scenes, ViewPointsSeeGoal>::episodes_ = nullptr;

constexpr char kVal[] = "val", kValHouse[] = "val-house";
using ShippedCheckpoints = TwentyEpisodes<kVal, false>;

// A GoalReacher file on ground-truth masks: SR and SPL at least these.
void expect_goalreacher_floor(const std::string& file, const sim::env::EvaluationConfig& config,
                              const std::vector<sim::task::Episode>& episodes, double sr, double spl) {
  ASSERT_EQ(episodes.size(), 20u);
  auto agent = rl::load_goalreacher_agent(kCheckpoints + file, "cpu");
  const auto r = sim::env::evaluate(config, episodes, *agent);
  EXPECT_EQ(r.outcomes.size(), 20u);
  EXPECT_GE(r.summary.mean.success, sr) << file;
  EXPECT_GE(r.summary.mean.spl, spl) << file;
}

// A SegDT file on its own masks: SR, SPL and per-frame goal IoU at least these.
void expect_segdt_floor(const std::string& file, const sim::env::EvaluationConfig& config,
                        const std::vector<sim::task::Episode>& episodes, double sr, double spl, double iou) {
  ASSERT_EQ(episodes.size(), 20u);
  segdt::SegDTAgent agent(kCheckpoints + file, "cpu", "predicted");
  const auto r = sim::env::evaluate(config, episodes, agent);
  EXPECT_EQ(r.outcomes.size(), 20u);
  EXPECT_GE(r.summary.mean.success, sr) << file;
  EXPECT_GE(r.summary.mean.spl, spl) << file;
  EXPECT_GT(agent.iou_frames(), 100) << file;
  EXPECT_GE(agent.mean_goal_iou(), iou) << file;
}

// A segmenter file on the follower's frames: goal mIoU at least `miou`, and 0.2 above its colour floor.
void expect_segmenter_floor(const std::string& file, const sim::task::TaskConfig& task,
                            const std::vector<sim::task::Episode>& episodes, double miou) {
  auto segmenter = seg::Segmenter::load(kCheckpoints + file);
  const auto frames = sim::dataset::spf_trajectory_frames(task, episodes, "", 2);
  ASSERT_GT(frames.size(), 100u);
  const auto j = seg::evaluate_segmenter(*segmenter, frames);
  EXPECT_GE(j["segmenter"]["miou_goal"].get<double>(), miou) << file << ": " << j["segmenter"].dump();
  EXPECT_GT(j["segmenter"]["miou_goal"].get<double>(), j["colour_baseline"]["miou_goal"].get<double>() + 0.2) << file;
}

TEST_F(ShippedCheckpoints, GoalReacherStaysAboveItsFloor) {
  // Card (goalreacher.md): val SR 0.920, SPL 0.816 on 200 episodes.
  expect_goalreacher_floor("goalreacher.pt", *config_, *episodes_, floor_of(0.920), floor_of(0.816));
}

TEST_F(ShippedCheckpoints, SegDTOnItsOwnMasksStaysAboveItsFloor) {
  // Card (segdt.md): on its own masks val SR 0.820, SPL 0.713 on 200 balanced episodes; per-frame
  // goal IoU 0.665.
  expect_segdt_floor("segdt.pt", *config_, *episodes_, floor_of(0.820), floor_of(0.713), floor_of(0.665));
}

TEST_F(ShippedCheckpoints, TheSegmenterStaysAboveItsFloor) {
  // Card (segmenter.md): goal mIoU 0.625 on follower frames of 200 val episodes.
  expect_segmenter_floor("segmenter.pt", config_->task, *episodes_, 0.4);
}

// The house files on val-house episodes of the task they were trained and measured with.
using ShippedHouseCheckpoints = TwentyEpisodes<kValHouse, true>;

TEST_F(ShippedHouseCheckpoints, TheHouseGoalReacherStaysAboveItsFloor) {
  // Card (goalreacher_house.md): val-house SR 0.895, SPL 0.754 on 200 episodes.
  expect_goalreacher_floor("goalreacher_house.pt", *config_, *episodes_, floor_of(0.895), floor_of(0.754));
}

TEST_F(ShippedHouseCheckpoints, TheHouseSegmenterStaysAboveItsFloor) {
  // Card (segmenter_house.md): goal mIoU 0.639 on follower frames of 200 val-house episodes.
  expect_segmenter_floor("segmenter_house.pt", config_->task, *episodes_, 0.4);
}

TEST_F(ShippedHouseCheckpoints, TheHouseSegDTStaysAboveItsFloor) {
  // Card (segdt_house.md, both phases): on its own masks val-house SR 0.410, SPL 0.327 on 200
  // balanced episodes; goal mIoU 0.695 per episode on the follower's trajectories. The SR and SPL
  // floors fail a policy that never arrives; the mask floor is the segmenters' (0.4).
  expect_segdt_floor("segdt_house.pt", *config_, *episodes_, floor_of(0.410), floor_of(0.327), 0.4);
}

TEST(ShippedLstde, FactNavigationStaysAboveItsFloor) {
  // Card (lstde.md): val SR 0.600, SPL 0.360 on 100 ObjectNav episodes (DAgger then PPO; the
  // DAgger clone alone: 0.340); the random agent 0.030.
  configure_torch(2);
  sim::env::EvaluationConfig config;
  config.task = lstde::LstdeConfig::default_task();
  config.envs = 4;
  config.threads = 2;
  const auto episodes = sim::env::generate_dataset(config.task, {"val", 20, 7, 2, true}).episodes;
  ASSERT_EQ(episodes.size(), 20u);
  auto agent = lstde::load_lstde_agent(kCheckpoints + "lstde.pt", {});
  const auto r = sim::env::evaluate(config, episodes, *agent);
  EXPECT_EQ(r.outcomes.size(), 20u);
  EXPECT_GE(r.summary.mean.success, floor_of(0.600));
  EXPECT_GE(r.summary.mean.spl, floor_of(0.360));
  EXPECT_GT(agent->steps(), 0);
}

// Each SAC policy on 20 val PointGoal episodes (4 scenes x 5, another seed than the cards');
// a policy that does not move scores SR 0.
void expect_sac_floor(const std::string& file, double min_success, double min_spl) {
  configure_torch(2);
  auto loaded = sac::load_sac_policy(kCheckpoints + file);
  const auto episodes = sac::sac_episodes(loaded.config, "val:4", 5, 11, 2);
  ASSERT_EQ(episodes.size(), 20u);
  const auto r = sac::evaluate_sac(loaded.policy, loaded.config, episodes, 4, 2, torch::kCPU);
  EXPECT_EQ(r.outcomes.size(), 20u);
  EXPECT_GE(r.summary.mean.success, min_success) << file;
  EXPECT_GE(r.summary.mean.spl, min_spl) << file;
}

TEST(ShippedSac, PointGoalPolicyStaysAboveItsFloor) {
  // Card (sac_pointgoal.md): val:16 x 20, SR 0.600, SPL 0.448.
  expect_sac_floor("sac_pointgoal.pt", floor_of(0.600), floor_of(0.448));
}

TEST(ShippedSac, DrqPointGoalPolicyStaysAboveItsFloor) {
  // Card (sac_pointgoal_drq.md): val:16 x 20, SR 0.869, SPL 0.810.
  expect_sac_floor("sac_pointgoal_drq.pt", floor_of(0.869), floor_of(0.810));
}

TEST(ShippedSac, NoWaypointsPolicyStaysAboveItsFloor) {
  // Card (sac_pointgoal_no_waypoints.md): val:16 x 20, SR 0.369, SPL 0.283 (the SPL floor is
  // below 0 at 20 episodes; the SR floor, 0.045, still fails a policy that never arrives).
  expect_sac_floor("sac_pointgoal_no_waypoints.pt", floor_of(0.369), floor_of(0.283));
}

}  // namespace
}  // namespace segnav::models
