// What SAC reads of a PointGoal environment: with the waypoints sensor its step vector is
// velocity, goal and 2 x waypoints floats; with task.waypoints 0 the sensor is not asked for and the
// vector is the same environment's velocity and goal alone (nothing privileged).
#include "models/sac/sac_observation.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <vector>

#include "sims/env/scene_library.h"
#include "sims/env/vector_env.h"
#include "tests/unit/models/sac/sac_test_support.h"

namespace segnav::models::sac {
namespace {

std::vector<float> first_step_vector(const SacConfig& config) {
  sim::env::VectorEnvConfig vc;
  vc.task = config.task;
  vc.sensors = sac_sensors(config.task);
  vc.scene_ids = {sim::env::scene_list("train:1").at(0)};
  vc.threads = 1;
  vc.seed = 7;
  sim::env::VectorEnv env(vc);
  EXPECT_EQ(env.observations().has("waypoints"), config.task.waypoints > 0);
  std::vector<float> out(static_cast<std::size_t>(config.sensor_size()), -1.f);
  sensor_vector(env.observations(), 0, out.data());
  return out;
}

TEST(SacObservation, WithoutWaypointsTheVectorIsVelocityAndGoalOnly) {
  auto config = test::tiny_config();
  config.task.waypoints = 3;
  const auto with = first_step_vector(config);
  ASSERT_EQ(with.size(), 10u);
  // The first waypoint lies ahead of the agent on the path to the goal, closer than the goal.
  EXPECT_GT(std::hypot(with[4], with[5]), 0.f);
  EXPECT_LE(std::hypot(with[4], with[5]), std::hypot(with[2], with[3]) + 1e-4f);
  config.task.waypoints = 0;
  config.validate();
  EXPECT_EQ(sac_sensors(config.task), (std::vector<std::string>{"rgb", "velocity", "point_goal"}));
  const auto without = first_step_vector(config);
  ASSERT_EQ(without.size(), 4u);
  EXPECT_TRUE(std::equal(without.begin(), without.end(), with.begin())) << "the same episode's velocity and goal";
}

}  // namespace
}  // namespace segnav::models::sac
