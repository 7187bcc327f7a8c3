// The frontier-based exploring oracle on houses: it finds goals it cannot see at the start, in
// houses where the depth-band explorer mostly collides, without bumping into things much.
#include "sims/env/frontier_explorer.h"

#include <gtest/gtest.h>

#include "sims/env/environment.h"
#include "sims/env/scene_library.h"

namespace segnav::sim::env {
namespace {

struct Tally {
  int episodes = 0, successes = 0, collisions = 0;
};

// Runs `act` on sampled ObjectNav episodes of a few validation houses.
template <class Act>
Tally explore(Act act) {
  task::TaskConfig config = task::TaskConfig::objectnav();
  config.view_points_see_goal = true;
  Tally t;
  for (const char* id : {"house_100001", "house_100002", "house_100004"}) {
    auto assets = std::make_shared<SceneAssets>(id, load_scene_by_id(id), config);
    const auto sampled = generate_episodes(*assets, config, 5, 11);
    Environment env(assets, config, 1, sampled);
    for (const auto& e : sampled) {
      env.reset(e);
      StepResult r;
      for (int s = 0; s < config.max_steps && !r.done; ++s) r = env.step(act(env));
      ++t.episodes;
      t.successes += r.outcome && r.outcome->success;
      t.collisions += r.outcome ? r.outcome->collisions : 0;
    }
  }
  return t;
}

TEST(FrontierExplorer, FindsUnseenGoalsInHousesWhereTheDepthBandExplorerCollides) {
  // (the two explorers run on the same sampled episodes)
  FrontierExplorer frontier;
  const Tally f = explore([&](Environment& env) { return frontier.next_action(env); });
  const Tally band = explore([](Environment& env) { return env.exploring_oracle_action(); });
  ASSERT_EQ(f.episodes, 15);
  EXPECT_GE(f.successes, band.successes + 3);
  EXPECT_LT(f.collisions * 3, band.collisions);
  EXPECT_LT(f.collisions, 40 * f.episodes);
}

TEST(FrontierExplorer, TheAgentIsRegisteredByNameAndACueTableMakesItLayoutGuided) {
  EXPECT_EQ(make_baseline_agent("frontier-explorer", 1)->name(), "frontier-explorer");
  EXPECT_EQ(FrontierExplorerAgent(std::vector<std::vector<float>>(kCategoryCount, std::vector<float>(kCategoryCount, 0.f))).name(),
            "layout-frontier-explorer");
}

TEST(FrontierExplorer, CuesInViewPullItTowardsThem) {
  // The same episodes with every category but the floor, walls and ceiling a cue for every goal:
  // the pull changes where it goes, so the actions differ somewhere.
  task::TaskConfig config = task::TaskConfig::objectnav();
  config.view_points_see_goal = true;
  auto assets = std::make_shared<SceneAssets>("house_100001", load_scene_by_id("house_100001"), config);
  const auto sampled = generate_episodes(*assets, config, 3, 11);
  std::vector<float> cues(kCategoryCount, 1.f);
  for (CategoryId c : {category::kVoid, category::kFloor, category::kWall, category::kCeiling}) cues[c] = 0.f;
  int differing = 0;
  for (const auto& e : sampled) {
    Environment a(assets, config, 1, {e}), b(assets, config, 1, {e});
    a.reset(e);
    b.reset(e);
    FrontierExplorer free, guided;
    for (int s = 0; s < 80; ++s) {
      const nav::Action x = free.next_action(a), y = guided.next_action(b, cues);
      differing += x != y;
      a.step(x);
      b.step(y);
      if (a.idle() || b.idle()) break;
    }
  }
  EXPECT_GT(differing, 0);
}

}  // namespace
}  // namespace segnav::sim::env
