#include "sims/env/cue_explorer.h"

#include <gtest/gtest.h>

#include <vector>

#include "sims/core/check.h"
#include "sims/env/environment.h"
#include "sims/env/scene_library.h"

namespace segnav::sim::env {
namespace {

std::shared_ptr<SceneAssets> assets(const std::string& id, const task::TaskConfig& config) {
  return std::make_shared<SceneAssets>(id, load_scene_by_id(id), config);
}

struct CategoryInView {
  double pixels = 0;
  float mean_depth = 0;
};

CategoryInView in_view(const Environment& env, std::size_t category) {
  const auto& f = env.frame();
  CategoryInView v;
  double depth = 0;
  for (std::size_t p = 0; p < f.category.size(); ++p)
    if (f.category[p] == category) {
      v.pixels += 1;
      depth += f.depth[p] > 0 ? f.depth[p] : env.config().camera.far_m;
    }
  if (v.pixels > 0) v.mean_depth = static_cast<float>(depth / v.pixels);
  return v;
}

bool is_furniture(std::size_t c) {
  const auto id = static_cast<CategoryId>(c);
  return id != category::kVoid && id != category::kFloor && id != category::kCeiling && id != category::kWall &&
         id != category::kDoor && id != category::kWindow && id != category::kLighting;
}

// With no cue at all the layout-guided oracle is the exploring oracle, step for step.
TEST(CueExplorer, WithoutCuesItIsTheExploringOracle) {
  const auto config = task::TaskConfig::objectnav();
  auto a = assets("apt_100003", config);
  const std::vector<float> none(static_cast<std::size_t>(kCategoryCount), 0.f);
  for (const auto& e : generate_episodes(*a, config, 4, 11)) {
    Environment x(a, config, 1), y(a, config, 1);
    x.reset(e);
    y.reset(e);
    CueExplorer explorer;
    StepResult r;
    for (int i = 0; i < 200 && !r.done; ++i) {
      const auto ax = explorer.next_action(x, none), ay = y.exploring_oracle_action();
      ASSERT_EQ(ax, ay) << e.episode_id << " step " << i;
      r = x.step(ax);
      y.step(ay);
    }
  }
}

// Given a piece of furniture in view as the goal's cue, the oracle turns to it and walks up to
// it before it explores on; the exploring oracle from the same start walks elsewhere.
TEST(CueExplorer, ItWalksUpToTheCueInView) {
  const auto config = task::TaskConfig::objectnav();
  int tried = 0, reached = 0, differed = 0;
  for (const std::string id : {"apt_100003", "apt_100004", "apt_100005", "apt_100006"}) {
    auto a = assets(id, config);
    for (const auto& e : generate_episodes(*a, config, 15, 3)) {
      Environment env(a, config, 1), plain(a, config, 1);
      env.reset(e);
      plain.reset(e);
      if (env.goal_fraction() >= config.min_goal_pixels) continue;
      // The farthest piece of furniture in view (not the goal) becomes the only cue.
      int cue = -1;
      float farthest = 2.5f;
      for (std::size_t c = 0; c < static_cast<std::size_t>(kCategoryCount); ++c) {
        const auto v = in_view(env, c);
        if (!is_furniture(c) || static_cast<int>(c) == env.goal_category() || v.pixels < 40) continue;
        if (v.mean_depth > farthest) {
          farthest = v.mean_depth;
          cue = static_cast<int>(c);
        }
      }
      if (cue < 0) continue;
      ++tried;
      std::vector<float> cues(static_cast<std::size_t>(kCategoryCount), 0.f);
      cues[static_cast<std::size_t>(cue)] = 3.f;
      CueExplorer explorer;
      float closest = farthest;
      for (int i = 0; i < 45; ++i) {
        if (env.goal_fraction() >= config.min_goal_pixels) break;
        const auto action = explorer.next_action(env, cues);
        ASSERT_NE(action, nav::Action::kStop) << "the goal has not been seen";
        differed += action != plain.exploring_oracle_action();
        env.step(action);
        plain.step(plain.exploring_oracle_action());
        const auto v = in_view(env, static_cast<std::size_t>(cue));
        if (v.pixels > 0) closest = std::min(closest, v.mean_depth);
      }
      reached += closest < 1.6f;
    }
  }
  ASSERT_GE(tried, 5) << "too few starts with furniture in view";
  EXPECT_GE(reached * 2, tried) << reached << " of " << tried << " walked up to their cue";
  EXPECT_GT(differed, tried) << "the cue did not change what the oracle does";
}

// A new episode forgets the cues tried in the last one, and once the goal has been in view the
// shortest path takes over as in the exploring oracle.
TEST(CueExplorer, ANewEpisodeStartsAfreshAndTheGoalInViewEndsTheSearch) {
  const auto config = task::TaskConfig::objectnav();
  auto a = assets("apt_100003", config);
  const auto episodes = generate_episodes(*a, config, 6, 5);
  std::vector<float> all(static_cast<std::size_t>(kCategoryCount), 0.f);
  for (std::size_t c = 0; c < all.size(); ++c) all[c] = is_furniture(c) ? 2.f : 0.f;
  Environment env(a, config, 1);
  CueExplorer reused;
  int successes = 0;
  for (const auto& e : episodes) {
    env.reset(e);
    Environment fresh_env(a, config, 1);
    fresh_env.reset(e);
    CueExplorer fresh;
    StepResult r;
    for (int i = 0; i < config.max_steps && !r.done; ++i) {
      const auto action = reused.next_action(env, all);
      ASSERT_EQ(action, fresh.next_action(fresh_env, all)) << e.episode_id << " step " << i;
      if (env.goal_fraction() >= config.min_goal_pixels) {
        ASSERT_EQ(action, env.oracle_action()) << "the goal is in view: the shortest path";
      }
      r = env.step(action);
      fresh_env.step(action);
    }
    successes += r.done && r.outcome && r.outcome->success;
  }
  EXPECT_GE(successes * 2, static_cast<int>(episodes.size())) << successes;
}

TEST(CueExplorer, TheAgentNamesAGoalWithoutACueRow) {
  VectorEnvConfig vc;
  vc.task = task::TaskConfig::objectnav();
  vc.scene_ids = {"apt_100003"};
  VectorEnv envs(vc);
  ASSERT_GE(envs.env(0).goal_category(), 1) << "every goal category comes after void";
  CueExplorerAgent agent(CueTable(1, std::vector<float>(static_cast<std::size_t>(kCategoryCount), 0.f)));
  SimulatorAccess sim(envs);
  try {
    agent.drive(sim);
    FAIL() << "a goal with no row in the cue table drove the agent";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("no row in the cue table"), std::string::npos) << e.what();
  }
}

}  // namespace
}  // namespace segnav::sim::env
