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

TEST(FrontierExplorer, TheAgentIsRegisteredByName) {
  EXPECT_EQ(make_baseline_agent("frontier-explorer", 1)->name(), "frontier-explorer");
}

}  // namespace
}  // namespace segnav::sim::env
