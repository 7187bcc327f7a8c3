// task.view_points_see_goal and the spf-view follower on houses: with view points that must see
// their object, the follower that faces the goal before stopping solves ObjectNav, where view
// points behind walls made the plain follower stop out of sight.
#include <gtest/gtest.h>

#include <algorithm>

#include "sims/env/environment.h"
#include "sims/env/scene_library.h"

namespace segnav::sim::env {
namespace {

struct Tally {
  int episodes = 0, successes = 0;
};

Tally follow(const std::string& scene_id, task::TaskConfig config, bool viewing) {
  auto assets = std::make_shared<SceneAssets>(scene_id, load_scene_by_id(scene_id), config);
  const auto episodes = generate_episodes(*assets, config, 8, 5);
  Environment env(assets, config, 1, episodes);
  Tally run;
  for (const auto& e : episodes) {
    env.reset(e);
    StepResult r;
    for (int s = 0; s < config.max_steps && !r.done; ++s) r = env.step(viewing ? env.viewing_oracle_action() : env.oracle_action());
    ++run.episodes;
    run.successes += r.outcome && r.outcome->success;
  }
  return run;
}

TEST(ViewPoints, TheViewingFollowerSolvesHouseObjectNavWhenViewPointsSeeTheirGoal) {
  task::TaskConfig config = task::TaskConfig::objectnav();
  config.view_points_see_goal = true;
  Tally viewing, plain;
  for (const char* id : {"house_100000", "house_100001", "house_100004"}) {
    const Tally v = follow(id, config, true), p = follow(id, config, false);
    viewing.episodes += v.episodes, viewing.successes += v.successes;
    plain.episodes += p.episodes, plain.successes += p.successes;
  }
  ASSERT_EQ(viewing.episodes, 24);
  EXPECT_GE(viewing.successes, 22) << "spf-view should solve nearly every episode";
  EXPECT_GE(viewing.successes, plain.successes);
}

TEST(ViewPoints, ViewPointsThatMustSeeTheGoalAreASubsetOfTheOthers) {
  task::TaskConfig loose = task::TaskConfig::objectnav();
  task::TaskConfig strict = loose;
  strict.view_points_see_goal = true;
  const Scene scene = load_scene_by_id("house_100002");
  SceneAssets a("house_100002", scene, loose), b("house_100002", scene, strict);
  int fewer = 0;
  for (int instance : a.instances_of(category::kToilet)) {
    const auto& all = a.view_cells(instance, 1.0f);
    const auto& seeing = b.view_cells(instance, 1.0f);
    ASSERT_LE(seeing.size(), all.size());
    ASSERT_FALSE(seeing.empty()) << "a toilet should be visible from somewhere near it";
    for (const auto& c : seeing)
      EXPECT_TRUE(std::any_of(all.begin(), all.end(), [&](const nav::ViewCell& o) { return o.cell == c.cell; }));
    fewer += seeing.size() < all.size();
  }
  EXPECT_GT(fewer, 0) << "some cells near a toilet are behind a wall or furniture";
}

}  // namespace
}  // namespace segnav::sim::env
