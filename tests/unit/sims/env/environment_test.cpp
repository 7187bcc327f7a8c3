#include "sims/env/environment.h"

#include <gtest/gtest.h>

#include <cmath>
#include <map>
#include <set>

#include "sims/core/check.h"
#include "sims/env/agents.h"
#include "sims/env/evaluation.h"
#include "sims/env/scene_library.h"
#include "sims/env/vector_env.h"

namespace segnav::sim::env {
namespace {

std::shared_ptr<SceneAssets> assets(const std::string& id, const task::TaskConfig& config) {
  return std::make_shared<SceneAssets>(id, load_scene_by_id(id), config);
}

TEST(SceneSets, TrainAndValAreDisjoint) {
  const auto train = scene_ids(scene_set("train")), val = scene_ids(scene_set("val"));
  for (const auto& v : val) EXPECT_EQ(std::find(train.begin(), train.end(), v), train.end()) << v;
  // Also for the largest train:N: no train scene is a val or test scene.
  const auto big = scene_ids(scene_set("train:100000")), test = scene_ids(scene_set("test"));
  EXPECT_EQ(big.size(), 100000u);
  std::set<std::string> held_out(val.begin(), val.end());
  held_out.insert(test.begin(), test.end());
  EXPECT_EQ(held_out.size(), val.size() + test.size()) << "val and test share a scene";
  for (const auto& id : big) ASSERT_EQ(held_out.count(id), 0u) << id;
  EXPECT_EQ(scene_ids(scene_set("val:3")).size(), 3u);
  EXPECT_THROW(scene_set("nope"), Error);
  EXPECT_THROW(load_scene_by_id("no_such_scene.glb"), Error);
}

// The selection split of each world shares no scene with its train, val or test set, even at the
// largest size each can be asked for.
TEST(SceneSets, TheSelectionSetsShareNoSceneWithTrainValOrTest) {
  for (const std::string world : {"", "-house"}) {
    const std::string select = "val" + world + "-select";
    std::set<std::string> reported;
    for (const std::string& set : {"train" + world, "val" + world, "test" + world}) {
      const auto ids = scene_ids(scene_set(set + ":100000"));
      reported.insert(ids.begin(), ids.end());
    }
    ASSERT_EQ(reported.size(), 300000u) << "train, val and test" << world << " overlap";
    const auto ids = scene_ids(scene_set(select + ":100000"));
    for (const auto& id : ids) ASSERT_EQ(reported.count(id), 0u) << select << ": " << id;
    EXPECT_EQ(scene_ids(scene_set(select)).size(), 20u);
  }
  EXPECT_EQ(scene_ids(scene_set("val-select")).front(), "apt_300000");
  EXPECT_EQ(scene_ids(scene_set("val-house-select")).front(), "house_300000");
}

TEST(Episodes, EveryGeneratedObjectGoalEpisodeSatisfiesItsConstraints) {
  const auto config = task::TaskConfig::objectgoal();
  for (const std::string id : {"apt_100000", "apt_100001", "apt_100002"}) {
    auto a = assets(id, config);
    const auto episodes = generate_episodes(*a, config, 15, 7);
    ASSERT_FALSE(episodes.empty()) << id;
    for (const auto& e : episodes) {
      std::string why;
      EXPECT_TRUE(check_episode(*a, config, e, &why)) << id << " " << e.episode_id << ": " << why;
      EXPECT_LE(e.geodesic_distance, config.max_start_distance);
      EXPECT_TRUE(is_goal_category(*category_from_name(e.object_category)));
      ASSERT_FALSE(e.goals.empty());
      EXPECT_FALSE(e.goals[0].view_points.empty());
    }
  }
}

TEST(Episodes, CheckRejectsEpisodesThatBreakTheConstraints) {
  const auto config = task::TaskConfig::objectgoal();
  auto a = assets("apt_100000", config);
  auto e = generate_episodes(*a, config, 1, 3).at(0);
  std::string why;
  auto far = e;
  far.geodesic_distance += 1.f;  // stored distance no longer matches
  EXPECT_FALSE(check_episode(*a, config, far, &why));
  // Some heading leaves the goal out of view, and there the check says so.
  bool hidden = false;
  for (int k = 1; k < 8 && !hidden; ++k) {
    auto turned = e;
    turned.start_rotation =
        task::rotation_from_yaw(task::yaw_from_rotation(e.start_rotation) + static_cast<float>(k * M_PI / 4));
    if (!check_episode(*a, config, turned, &why)) {
      EXPECT_EQ(why, "goal not visible at the start");
      hidden = true;
    }
  }
  EXPECT_TRUE(hidden) << "no heading hid the goal: the visibility constraint is not checked";
  auto outside = e;
  outside.start_position = {1000.f, 0.f, 1000.f};
  EXPECT_FALSE(check_episode(*a, config, outside, &why));
  EXPECT_EQ(why, "start is not navigable");
}

TEST(Environment, ObjectGoalRewardAndSuccessFollowTheTask) {
  auto config = task::TaskConfig::objectgoal();
  auto a = assets("apt_100003", config);
  Environment env(a, config, 11);
  const float d0 = env.distance_to_goal();
  ASSERT_TRUE(std::isfinite(d0));
  EXPECT_GE(env.goal_fraction(), config.min_goal_pixels);  // goal in the first frame
  float total = 0;
  StepResult r;
  for (int i = 0; i < config.max_steps && !r.done; ++i) {
    const float before = env.distance_to_goal();
    const auto action = env.oracle_action();
    r = env.step(action);
    total += r.reward;
    if (!r.done) {
      const float progress = std::max(0.f, before - config.success_distance) -
                             std::max(0.f, env.distance_to_goal() - config.success_distance);
      EXPECT_NEAR(r.reward, progress + config.slack_reward, 1e-4f);
    }
  }
  ASSERT_TRUE(r.done);
  ASSERT_TRUE(r.outcome.has_value());
  EXPECT_TRUE(r.outcome->success);
  EXPECT_LE(r.outcome->final_distance, config.success_distance);
  const auto m = task::compute_metrics(*r.outcome, config.success_distance);
  EXPECT_GT(m.spl, 0.5f);
  EXPECT_EQ(env.steps(), 0);  // auto-reset started the next episode
}

TEST(Environment, WalkingOnInsideTheSuccessRegionEarnsNothing) {
  const auto config = task::TaskConfig::objectgoal();
  Environment env(assets("apt_100003", config), config, 11);
  while (env.oracle_action() != nav::Action::kStop) {
    ASSERT_FALSE(env.step(env.oracle_action()).done);
  }
  // The follower would stop here, just inside the radius; walk on towards the goal instead.
  int closer = 0;
  for (int i = 0; i < 3; ++i) {
    const float before = env.distance_to_goal();
    const auto r = env.step(nav::Action::kForward);
    ASSERT_FALSE(r.done);
    ASSERT_LE(env.distance_to_goal(), config.success_distance);
    closer += env.distance_to_goal() < before - 0.05f;
    EXPECT_FLOAT_EQ(r.reward, config.slack_reward);  // no progress reward for overshooting
  }
  EXPECT_GT(closer, 0);  // the steps did bring the agent nearer the object
  const auto stop = env.step(nav::Action::kStop);
  ASSERT_TRUE(stop.done);
  EXPECT_TRUE(stop.outcome->success);
  const auto m = task::compute_metrics(*stop.outcome, config.success_distance);
  EXPECT_LT(m.spl, 0.95f);  // the extra steps cost SPL, and nothing paid for them
}

// ObjectNav (L-sTDE): stopping in the success region succeeds only with the goal in view.
TEST(Environment, ObjectNavStopNeedsTheGoalInView) {
  const auto config = task::TaskConfig::objectnav();
  auto a = assets("apt_100001", config);
  int checked = 0;
  for (std::uint64_t seed = 1; seed <= 6 && checked < 2; ++seed) {
    Environment looking(a, config, seed), turned(a, config, seed);  // the same episode twice
    ASSERT_EQ(looking.episode().episode_id, turned.episode().episode_id);
    for (int i = 0; i < config.max_steps && looking.oracle_action() != nav::Action::kStop; ++i) {
      const auto action = looking.oracle_action();
      looking.step(action);
      turned.step(action);
    }
    if (looking.oracle_action() != nav::Action::kStop || looking.goal_fraction() < config.min_goal_pixels) continue;
    // Turn the second one until the goal is out of view (if any heading hides it here).
    for (int k = 0; k < 24 && turned.goal_fraction() >= config.min_goal_pixels; ++k) turned.step(nav::Action::kTurnRight);
    if (turned.goal_fraction() >= config.min_goal_pixels) continue;
    const auto in_view = looking.step(nav::Action::kStop), out_of_view = turned.step(nav::Action::kStop);
    ASSERT_TRUE(in_view.done && out_of_view.done);
    EXPECT_TRUE(in_view.outcome->success) << "seed " << seed << ": in the region, goal in view";
    EXPECT_FALSE(out_of_view.outcome->success) << "seed " << seed << ": in the region, goal behind the agent";
    EXPECT_LE(out_of_view.outcome->final_distance, in_view.outcome->final_distance + 0.01f) << "turning does not move it";
    ++checked;
  }
  EXPECT_EQ(checked, 2) << "two episodes where the follower stops in view and a turn hides the goal";
}

TEST(Environment, StoppingFarFromTheGoalFails) {
  const auto config = task::TaskConfig::objectgoal();
  Environment env(assets("apt_100004", config), config, 5);
  const auto r = env.step(nav::Action::kStop);
  ASSERT_TRUE(r.done);
  EXPECT_FALSE(r.outcome->success);  // episodes start > success distance away
  EXPECT_EQ(r.outcome->steps, 1);
}

TEST(Environment, PointGoalContinuousControlReachesTheGoalWhenSteeredAtIt) {
  auto config = task::TaskConfig::pointgoal();
  config.continuous = true;
  config.max_steps = 400;
  Environment env(assets("apt_100005", config), config, 2);
  StepResult r;
  for (int i = 0; i < config.max_steps && !r.done; ++i) {
    // Steer along the shortest path: aim at the follower's preferred heading.
    const auto a = env.oracle_action();
    const float angular = a == nav::Action::kTurnLeft ? 60.f : a == nav::Action::kTurnRight ? -60.f : 0.f;
    r = env.step_continuous(a == nav::Action::kForward ? 1.f : 0.f, angular);
  }
  ASSERT_TRUE(r.done);
  EXPECT_TRUE(r.outcome->success);
  EXPECT_LE(r.outcome->final_distance, config.success_distance);
}

TEST(Environment, PointGoalWaypointsWalkTheShortestPathAndVelocityIsWhatTheAgentMoved) {
  auto config = task::TaskConfig::pointgoal();
  config.continuous = true;
  Environment env(assets("apt_100006", config), config, 3);
  EXPECT_EQ(env.velocity()[0], 0.f);
  const auto w = env.waypoints();
  ASSERT_EQ(w.size(), 2u * config.waypoints);
  // Consecutive waypoints lie at most the spacing apart (the path bends between them), the first
  // one the spacing from the agent, and all within the path's length of it.
  float previous_x = 0, previous_y = 0;
  for (int k = 0; k < config.waypoints; ++k) {
    const float x = w[2 * k], y = w[2 * k + 1];
    EXPECT_LE(std::hypot(x - previous_x, y - previous_y), config.waypoint_spacing_m + 1e-3f) << k;
    EXPECT_LE(std::hypot(x, y), (k + 1) * config.waypoint_spacing_m + 1e-3f) << k;
    previous_x = x;
    previous_y = y;
  }
  EXPECT_NEAR(std::hypot(w[0], w[1]), config.waypoint_spacing_m, 0.05f);
  // Past the goal the goal repeats: near it, the last waypoints are the goal itself.
  StepResult r;
  for (int i = 0; i < config.max_steps && !r.done && env.distance_to_goal() > 0.8f; ++i) {
    const auto a = env.oracle_action();
    r = env.step_continuous(a == nav::Action::kForward ? 1.f : 0.f,
                            a == nav::Action::kTurnLeft ? 60.f : a == nav::Action::kTurnRight ? -60.f : 0.f);
    if (a == nav::Action::kForward) {
      const auto v = env.velocity();
      EXPECT_GE(v[0], 0.f);
      EXPECT_LE(v[0], config.max_linear_mps + 1e-4f);
      EXPECT_FLOAT_EQ(v[1], 0.f);
    }
  }
  ASSERT_FALSE(r.done);
  const auto near = env.waypoints();
  const auto g = env.point_goal();
  EXPECT_NEAR(near[2 * config.waypoints - 2], g[0] * std::cos(g[1]), 0.05f);
  EXPECT_NEAR(near[2 * config.waypoints - 1], g[0] * std::sin(g[1]), 0.05f);
  // A turn in place: angular velocity in rad/s, no linear motion.
  env.step_continuous(0.f, 45.f);
  EXPECT_FLOAT_EQ(env.velocity()[0], 0.f);
  EXPECT_NEAR(env.velocity()[1], 45.f * M_PI / 180.f, 1e-5);
}

TEST(VectorEnv, MatchesSingleEnvironmentsWithTheSameSeeds) {
  auto config = task::TaskConfig::objectgoal();
  VectorEnvConfig vc;
  vc.task = config;
  vc.scene_ids = {"apt_3", "apt_4", "apt_5"};
  vc.seed = 40;
  vc.threads = 2;
  VectorEnv vector_env(vc);
  std::vector<std::unique_ptr<Environment>> singles;
  for (std::size_t i = 0; i < vc.scene_ids.size(); ++i)
    singles.push_back(std::make_unique<Environment>(assets(vc.scene_ids[i], config), config, vc.seed + i));
  RandomAgent agent(9);
  const std::size_t pixels = static_cast<std::size_t>(config.camera.width) * config.camera.height;
  for (int step = 0; step < 80; ++step) {
    const auto actions = agent.act(vector_env.observations());
    const auto& batch = vector_env.step(actions);
    for (std::size_t i = 0; i < singles.size(); ++i) {
      const auto r = singles[i]->step(actions[i]);
      const auto& f = singles[i]->frame();
      ASSERT_TRUE(std::equal(f.depth.begin(), f.depth.end(), batch.get<float>("depth").begin() + static_cast<long>(i * pixels)))
          << "env " << i << " step " << step;
      ASSERT_TRUE(std::equal(f.rgb.begin(), f.rgb.end(), batch.get<std::uint8_t>("rgb").begin() + static_cast<long>(3 * i * pixels)));
      ASSERT_TRUE(std::equal(singles[i]->goal_mask().begin(), singles[i]->goal_mask().end(),
                             batch.get<std::uint8_t>("goal_mask").begin() + static_cast<long>(i * pixels)));
      EXPECT_EQ(batch.reward[i], r.reward);
      EXPECT_EQ(batch.done[i], r.done);
      EXPECT_EQ(batch.episode_start[i], singles[i]->steps() == 0);
      EXPECT_EQ(batch.get<std::int32_t>("goal_category")[i], singles[i]->goal_category());
      EXPECT_EQ(batch.get<float>("gps_compass")[3 * i + 2], singles[i]->gps_compass()[2]);
    }
  }
}

TEST(Evaluation, ShortestPathFollowerSucceedsOnGeneratedEpisodes) {
  const auto config = task::TaskConfig::objectgoal();
  std::vector<task::Episode> episodes;
  for (const std::string id : {"apt_100006", "apt_100007"}) {
    auto a = assets(id, config);
    const auto more = generate_episodes(*a, config, 10, 1);
    episodes.insert(episodes.end(), more.begin(), more.end());
  }
  EvaluationConfig ec;
  ec.task = config;
  ec.envs = 2;
  ShortestPathAgent spf;
  const auto result = evaluate(ec, episodes, spf);
  ASSERT_EQ(result.outcomes.size(), episodes.size());
  EXPECT_GE(result.summary.mean.success, 0.95f);
  EXPECT_GE(result.summary.mean.spl, 0.75f);
  const auto j = result.to_json(config.success_distance);
  const auto& sr = j["intervals"]["success"];
  EXPECT_NEAR(sr["mean"].get<double>(), result.summary.mean.success, 1e-6);
  EXPECT_LE(sr["low"].get<double>(), sr["mean"].get<double>());
  EXPECT_GE(sr["high"].get<double>(), sr["mean"].get<double>());
  EXPECT_EQ(sr["episodes"], static_cast<int>(episodes.size()));
  RandomAgent random(3);
  EXPECT_LT(evaluate(ec, episodes, random).summary.mean.success, result.summary.mean.success);
}

TEST(Evaluation, BalancedEpisodeSetsHoldEqualEpisodesPerGoalCategory) {
  const auto config = task::TaskConfig::objectgoal();
  auto spread = [](const task::EpisodeDataset& d) {
    std::map<std::string, int> n;
    for (const auto& e : d.episodes) ++n[e.object_category];
    int lo = 1 << 30, hi = 0;
    for (const auto& [c, k] : n) lo = std::min(lo, k), hi = std::max(hi, k);
    return std::pair{static_cast<int>(n.size()), hi - lo};
  };
  std::vector<std::string> skipped;
  const auto balanced = generate_dataset(config, {"val", 60, 0, 2, true}, {}, &skipped);
  const auto plain = generate_dataset(config, {"val", 60, 0, 2});
  EXPECT_TRUE(skipped.empty()) << skipped.front();
  EXPECT_EQ(balanced.episodes.size(), 60u);
  const auto [categories, imbalance] = spread(balanced);
  EXPECT_EQ(categories, 6) << "the six goal categories";
  EXPECT_LE(imbalance, 1) << "equal counts (the remainder spread one each)";
  EXPECT_GT(spread(plain).second, imbalance) << "without balancing the scenes' own mix shows";
  EXPECT_EQ(balanced.extra["segnav"]["balanced"].size(), 6u);
  std::set<std::string> scenes;
  for (const auto& e : balanced.episodes) scenes.insert(e.scene_id);
  EXPECT_GE(scenes.size(), 10u) << "spread over the scenes";
}


// The exploring oracle (L-sTDE's teacher) explores by its view: until the goal has been in sight,
// two environments that differ only in their goal act alike; once it is seen, the shortest path
// takes over and most such episodes end in success.
TEST(Environment, TheExploringOracleIgnoresAGoalItHasNotSeen) {
  const auto config = task::TaskConfig::objectnav();
  auto a = assets("apt_100003", config);
  const auto& present = a->goal_categories_present(config.success_distance);
  ASSERT_GE(present.size(), 2u);
  const auto episodes = generate_episodes(*a, config, 12, 5);
  int compared = 0, successes = 0, explored_steps = 0;
  for (const auto& e : episodes) {
    auto other = e;
    for (auto c : present)
      if (category_info(c).name != e.object_category) other.object_category = std::string(category_info(c).name);
    Environment x(a, config, 1), y(a, config, 1);
    x.reset(e);
    y.reset(other);
    const auto seen = [&](const Environment& env) { return env.goal_fraction() >= config.min_goal_pixels; };
    if (seen(x) || seen(y)) continue;
    ++compared;
    bool x_saw = false, y_saw = false;
    StepResult rx;
    for (int i = 0; i < config.max_steps && !rx.done; ++i) {
      x_saw = x_saw || seen(x);
      y_saw = y_saw || seen(y);
      const auto ax = x.exploring_oracle_action(), ay = y.exploring_oracle_action();
      if (!x_saw && !y_saw) {
        ASSERT_EQ(ax, ay) << e.episode_id << " step " << i << ": the goal steered the oracle before it was seen";
        ASSERT_NE(ax, nav::Action::kStop);
        ++explored_steps;
      }
      rx = x.step(ax);
      if (!y_saw || !x_saw) y.step(ay);
    }
    successes += rx.done && rx.outcome && rx.outcome->success;
  }
  ASSERT_GE(compared, 3) << "too few episodes start with the goal out of view";
  EXPECT_GT(explored_steps, 3 * compared);
  EXPECT_GE(successes * 2, compared) << successes << " of " << compared;
}

// With a stopping distance inside the success region the exploring oracle walks on past the
// region's edge: it stops closer to the goal than the plain oracle, never outside the region, and
// succeeds as often.
TEST(Environment, TheExploringOracleStopsWhereItIsTold) {
  const auto config = task::TaskConfig::objectnav();
  auto a = assets("apt_100003", config);
  const auto episodes = generate_episodes(*a, config, 12, 7);
  const float stop_distance = 0.6f;
  struct Ending {
    int successes = 0, stops = 0;
    double distance = 0;  // summed over the episodes that stopped
  };
  auto run = [&](float stop) {
    Ending end;
    for (const auto& e : episodes) {
      Environment env(a, config, 1);
      env.reset(e);
      StepResult r;
      for (int i = 0; i < config.max_steps && !r.done; ++i) {
        const auto action = env.exploring_oracle_action(stop);
        if (action == nav::Action::kStop) {
          ++end.stops;
          end.distance += env.distance_to_goal();
          EXPECT_LE(env.distance_to_goal(), config.success_distance) << e.episode_id << ": stopped outside the region";
        }
        r = env.step(action);
      }
      end.successes += r.done && r.outcome && r.outcome->success;
    }
    return end;
  };
  const auto plain = run(-1.f), closer = run(stop_distance);
  ASSERT_GE(plain.stops, 6);
  ASSERT_GE(closer.stops, 6);
  EXPECT_LT(closer.distance / closer.stops, plain.distance / plain.stops - 0.2);
  EXPECT_LE(closer.distance / closer.stops, stop_distance + 0.1);
  EXPECT_GE(closer.successes, plain.successes - 1) << closer.successes << " vs " << plain.successes;
}

}  // namespace
}  // namespace segnav::sim::env
