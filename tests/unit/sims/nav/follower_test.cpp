// Tests sims/nav/follower: the greedy geodesic follower reaches goals from many starts with a
// short path, stops inside the success radius, and does not thrash left/right.
#include "sims/nav/follower.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <numbers>
#include <random>

#include "tests/unit/sims/nav_test_scenes.h"

namespace segnav::sim::nav {
namespace {

struct Episode {
  bool stopped = false;
  float path_length = 0.f;
  float final_distance = kInfinity;
  int steps = 0;
  int flips = 0;  // a turn straight after the opposite turn
};

Episode run(const PathFinder& pf, GreedyFollower& follower, AgentPose pose,
            const DistanceField& goal, float success, int max_steps = 500) {
  Episode e;
  follower.reset();
  Action previous = Action::kStop;
  for (; e.steps < max_steps; ++e.steps) {
    const Action a = follower.next_action(pose.position, pose.yaw, goal, success);
    if (a == Action::kStop) {
      e.stopped = true;
      break;
    }
    if ((a == Action::kTurnLeft && previous == Action::kTurnRight) ||
        (a == Action::kTurnRight && previous == Action::kTurnLeft))
      ++e.flips;
    const AgentPose next = apply_action(pf, pose, a, follower.spec());
    e.path_length += (next.position - pose.position).norm();
    pose = next;
    previous = a;
  }
  e.final_distance = pf.distance(goal, pose.position);
  return e;
}

void expect_reaches_from_many_starts(const Scene& scene, const Eigen::Vector3f& goal,
                                     float success, unsigned seed) {
  const PathFinder pf(scene);
  GreedyFollower follower(pf);
  const auto field = pf.goal_field(goal);
  std::mt19937 rng(seed);
  std::uniform_real_distribution<float> yaw(-std::numbers::pi_v<float>, std::numbers::pi_v<float>);
  int episodes = 0;
  float worst_ratio = 0.f;
  for (int k = 0; k < 60; ++k) {
    const Eigen::Vector3f start = pf.grid().random_navigable_point(rng, pf.grid().largest_island());
    const float geodesic = field->distance(start);
    if (geodesic <= success + 0.5f) continue;  // too close to say anything about the path
    ++episodes;
    const Episode e = run(pf, follower, {start, yaw(rng)}, *field, success);
    EXPECT_TRUE(e.stopped) << "start " << start.transpose() << " steps " << e.steps;
    EXPECT_LE(e.final_distance, success) << "start " << start.transpose();
    EXPECT_LE(e.path_length, 1.15f * geodesic)
        << "start " << start.transpose() << " geodesic " << geodesic;
    EXPECT_EQ(e.flips, 0) << "start " << start.transpose();
    worst_ratio = std::max(worst_ratio, e.path_length / geodesic);
  }
  std::printf("%s: %d episodes, worst path length / geodesic %.3f\n", scene.name.c_str(),
              episodes, worst_ratio);
  EXPECT_GT(episodes, 30);
}

TEST(GreedyFollower, ForwardDirectionConvention) {
  EXPECT_NEAR((forward_direction(0.f) - Eigen::Vector3f(0, 0, -1)).norm(), 0.f, 1e-6f);
  // Positive yaw turns left (counter-clockwise seen from above): from -Z to -X.
  EXPECT_NEAR((forward_direction(std::numbers::pi_v<float> / 2) - Eigen::Vector3f(-1, 0, 0)).norm(),
              0.f, 1e-6f);
}

TEST(GreedyFollower, ReachesTheEndOfTheLCorridor) {
  expect_reaches_from_many_starts(test::l_corridor(), {3.5f, 0.f, 3.5f}, 0.36f, 1);
  expect_reaches_from_many_starts(test::l_corridor(), {0.5f, 0.f, 0.5f}, 1.0f, 2);
}

TEST(GreedyFollower, ReachesTheOtherRoomThroughTheDoor) {
  expect_reaches_from_many_starts(test::two_rooms(), {8.f, 0.f, 4.f}, 0.36f, 3);
  expect_reaches_from_many_starts(test::two_rooms(), {1.f, 0.f, 1.f}, 1.0f, 4);
}

TEST(GreedyFollower, ReachesAnObject) {
  const PathFinder pf(test::two_rooms());
  GreedyFollower follower(pf);
  const auto field = pf.object_field(2);  // the chair in the right room
  const Episode e = run(pf, follower, {{1.f, 0.f, 4.f}, 0.f}, *field, 1.0f);
  EXPECT_TRUE(e.stopped);
  EXPECT_LE(e.final_distance, 1.0f);
}

TEST(GreedyFollower, StopsAtOnceWhenAlreadyThere) {
  const PathFinder pf(test::two_rooms());
  GreedyFollower follower(pf);
  const auto field = pf.goal_field({2.f, 0.f, 2.f});
  EXPECT_EQ(follower.next_action({2.2f, 0.f, 2.f}, 1.f, *field, 1.f), Action::kStop);
}

TEST(GreedyFollower, StopsForUnreachableGoals) {
  const PathFinder pf(test::two_rooms(0.f));
  GreedyFollower follower(pf);
  const auto field = pf.goal_field({8.f, 0.f, 4.f});
  EXPECT_EQ(follower.next_action({2.f, 0.f, 2.f}, 0.f, *field, 1.f), Action::kStop);
}

}  // namespace
}  // namespace segnav::sim::nav
