#include "sims/task/metrics.h"

#include <gtest/gtest.h>

#include <limits>

#include "sims/core/check.h"
#include "sims/task/intervals.h"

namespace segnav::sim::task {
namespace {

TEST(Metrics, SuccessfulEpisodeWithDetour) {
  // d0 = 4 m, walked 5 m, stopped 0.5 m from the goal: SPL = 4/5.
  const EpisodeOutcome o{"1", "s", "chair", true, 4.f, 0.5f, 5.f, 20, 2};
  const auto m = compute_metrics(o, 1.f);
  EXPECT_FLOAT_EQ(m.success, 1.f);
  EXPECT_FLOAT_EQ(m.spl, 0.8f);
  EXPECT_FLOAT_EQ(m.soft_spl, 0.8f);
  EXPECT_FLOAT_EQ(m.dts, 0.f);
  EXPECT_FLOAT_EQ(m.collisions, 2.f);
}

TEST(Metrics, ObjectGoalSplIsMeasuredToTheSuccessRegion) {
  // 4 m from the object with a 1 m success radius: the shortest successful path is 3 m.
  EpisodeOutcome o{"1", "s", "chair", true, 4.f, 0.8f, 3.2f, 14, 0};
  o.shortest_path_length = 3.f;
  EXPECT_FLOAT_EQ(compute_metrics(o, 1.f).spl, 3.f / 3.2f);
  o.path_length = 2.9f;  // cannot beat the shortest path: efficiency capped at 1
  EXPECT_FLOAT_EQ(compute_metrics(o, 1.f).spl, 1.f);
}

TEST(Metrics, FailedEpisodeKeepsProgressInSoftSpl) {
  // d0 = 4, dT = 3 (progress 0.25), path 2 m (shorter than d0: efficiency 1).
  const EpisodeOutcome o{"2", "s", "bed", false, 4.f, 3.f, 2.f, 64, 0};
  const auto m = compute_metrics(o, 1.f);
  EXPECT_FLOAT_EQ(m.success, 0.f);
  EXPECT_FLOAT_EQ(m.spl, 0.f);
  EXPECT_FLOAT_EQ(m.soft_spl, 0.25f);
  EXPECT_FLOAT_EQ(m.dts, 2.f);
  // Moving away gives no negative progress.
  const auto away = compute_metrics({"3", "s", "bed", false, 4.f, 6.f, 8.f, 64, 0}, 1.f);
  EXPECT_FLOAT_EQ(away.soft_spl, 0.f);
  EXPECT_FLOAT_EQ(away.dts, 5.f);
}

TEST(Metrics, UnreachableFinalDistanceIsNotANumberTrap) {
  const EpisodeOutcome o{"4", "s", "tv_monitor", false, 3.f, std::numeric_limits<float>::infinity(), 1.f, 5, 0};
  const auto m = compute_metrics(o, 1.f);
  EXPECT_FLOAT_EQ(m.soft_spl, 0.f);
  EXPECT_FLOAT_EQ(m.dts, 3.f);
}

TEST(Metrics, SummaryAveragesOverallAndPerCategory) {
  const std::vector<EpisodeOutcome> outcomes = {
      {"1", "s", "chair", true, 4.f, 0.5f, 5.f, 20, 2},
      {"2", "s", "bed", false, 4.f, 3.f, 2.f, 64, 0},
      {"3", "s", "chair", true, 2.f, 0.2f, 2.f, 10, 0},
  };
  const auto s = summarise(outcomes, 1.f);
  EXPECT_EQ(s.episodes, 3);
  EXPECT_FLOAT_EQ(s.mean.success, 2.f / 3.f);
  EXPECT_FLOAT_EQ(s.mean.spl, (0.8f + 0.f + 1.f) / 3.f);
  EXPECT_EQ(s.per_category.at("chair").first, 2);
  EXPECT_FLOAT_EQ(s.per_category.at("chair").second.spl, 0.9f);
  EXPECT_FLOAT_EQ(s.per_category.at("bed").second.soft_spl, 0.25f);
  const auto j = to_json(s);
  EXPECT_EQ(j["overall"]["episodes"], 3);
  EXPECT_EQ(j["per_category"]["chair"]["episodes"], 2);
}

TEST(Intervals, TheSceneBootstrapBracketsTheMeanAndIgnoresTheUnmeasured) {
  // Scene a: 1, 1, 1; scene b: 0, 0, 0; scene c: 1, 0 and one unmeasured value.
  const std::vector<double> values = {1, 1, 1, 0, 0, 0, 1, 0, -1};
  const std::vector<std::string> scenes = {"a", "a", "a", "b", "b", "b", "c", "c", "c"};
  const auto j = mean_with_interval(values, scenes);
  EXPECT_EQ(j["episodes"], 8);
  EXPECT_DOUBLE_EQ(j["mean"].get<double>(), 4.0 / 8.0);
  EXPECT_LT(j["low"].get<double>(), 0.5);
  EXPECT_GT(j["high"].get<double>(), 0.5);
  EXPECT_GE(j["low"].get<double>(), 0.0);
  EXPECT_LE(j["high"].get<double>(), 1.0);
  EXPECT_EQ(mean_with_interval(values, scenes), j) << "the same interval every time";

  // One scene alone has nothing to resample: the interval is the point.
  const auto one = mean_with_interval({1, 0, 1, 1}, {"a", "a", "a", "a"});
  EXPECT_DOUBLE_EQ(one["low"].get<double>(), 0.75);
  EXPECT_DOUBLE_EQ(one["high"].get<double>(), 0.75);
  // Scenes that agree give a narrower interval than scenes that disagree.
  const auto agree = mean_with_interval({1, 0, 1, 0, 1, 0}, {"a", "a", "b", "b", "c", "c"});
  EXPECT_LT(agree["high"].get<double>() - agree["low"].get<double>(), j["high"].get<double>() - j["low"].get<double>());
  EXPECT_TRUE(mean_with_interval({-1, -1}, {"a", "b"})["mean"].is_null());
}

// Two sets of different episodes: b − a of their means, each side's scenes resampled on its own.
TEST(Intervals, AnUnpairedDifferenceBracketsTheDifferenceOfMeans) {
  const std::vector<double> typical = {1, 1, 1, 0, 1, 1, -1};
  const std::vector<std::string> typical_scenes = {"a", "a", "b", "b", "c", "c", "c"};
  const std::vector<double> atypical = {0, 1, 0, 0, 0, 1};
  const std::vector<std::string> atypical_scenes = {"x", "x", "y", "y", "z", "z"};
  const auto d = unpaired_difference(typical, typical_scenes, atypical, atypical_scenes);
  EXPECT_EQ(d["episodes"], 12) << "the unmeasured value is left out";
  EXPECT_NEAR(d["mean"].get<double>(), 2.0 / 6.0 - 5.0 / 6.0, 1e-12);
  EXPECT_LE(d["low"].get<double>(), d["mean"].get<double>());
  EXPECT_GE(d["high"].get<double>(), d["mean"].get<double>());
  EXPECT_LT(d["low"].get<double>(), d["high"].get<double>()) << "scenes that disagree give an interval, not a point";
  EXPECT_EQ(unpaired_difference(typical, typical_scenes, atypical, atypical_scenes), d) << "deterministic";
  // Two sides of one scene each, every value alike: nothing to resample, the interval is the point.
  const auto point = unpaired_difference({1, 1}, {"a", "a"}, {0, 0}, {"b", "b"});
  EXPECT_DOUBLE_EQ(point["low"].get<double>(), -1.0);
  EXPECT_DOUBLE_EQ(point["high"].get<double>(), -1.0);
  EXPECT_TRUE(unpaired_difference({-1}, {"a"}, {1}, {"b"})["mean"].is_null());
  EXPECT_THROW(unpaired_difference({1, 0}, {"a"}, {1}, {"b"}), Error);
}

// Two evaluations compared episode by episode: matched by scene and episode id (B's extra episode
// and A's missing one are left out), optionally over one goal placement; clear errors otherwise.
TEST(Intervals, PairedDifferencesMatchEpisodesAndFilterByPlacement) {
  auto episode = [](const std::string& scene, const std::string& id, double success, double spl,
                    const std::string& placement) {
    return nlohmann::json{{"scene_id", scene}, {"episode_id", id}, {"success", success}, {"spl", spl},
                          {"soft_spl", spl}, {"goal_placement", placement}};
  };
  nlohmann::json a{{"episodes",
                    {episode("s1", "1", 1, 0.5, "typical"), episode("s1", "2", 0, 0, "atypical"),
                     episode("s2", "3", 1, 0.8, "atypical"), episode("s2", "4", 0, 0, "typical")}}};
  nlohmann::json b{{"episodes",
                    {episode("s1", "1", 1, 0.7, "typical"), episode("s1", "2", 1, 0.4, "atypical"),
                     episode("s2", "3", 0, 0, "atypical"), episode("s3", "9", 1, 1, "typical")}}};
  const auto all = paired_differences(a, b);
  EXPECT_EQ(all["episodes"], 3) << "episode 4 is not in B, episode 9 not in A";
  const auto& success = all["metrics"]["success"];
  EXPECT_DOUBLE_EQ(success["a"].get<double>(), 2.0 / 3.0);
  EXPECT_DOUBLE_EQ(success["b"].get<double>(), 2.0 / 3.0);
  EXPECT_NEAR(success["b_minus_a"]["mean"].get<double>(), 0.0, 1e-12);  // +1 on episode 2, -1 on episode 3
  EXPECT_NEAR(all["metrics"]["spl"]["b_minus_a"]["mean"].get<double>(), (0.2 + 0.4 - 0.8) / 3.0, 1e-12);
  EXPECT_LT(success["b_minus_a"]["low"].get<double>(), 0.0);
  const auto misplaced = paired_differences(a, b, "atypical");
  EXPECT_EQ(misplaced["episodes"], 2);
  EXPECT_EQ(misplaced["goal_placement"], "atypical");
  EXPECT_THROW(paired_differences(a, nlohmann::json{{"agent", "spf"}}), Error);
  EXPECT_THROW(paired_differences(a, nlohmann::json{{"episodes", {episode("s9", "1", 1, 1, "typical")}}}), Error);
  auto no_metric = b;
  no_metric["episodes"][0].erase("spl");
  EXPECT_THROW(paired_differences(a, no_metric), Error);
}

}  // namespace
}  // namespace segnav::sim::task
