// Tests sims/nav/geodesic: distances against analytic shortest paths, unreachable goals, object
// view cells, the cache.
#include "sims/nav/geodesic.h"

#include <gtest/gtest.h>

#include <cmath>
#include <random>
#include <utility>
#include <cstdio>

#include "tests/unit/sims/nav_test_scenes.h"

namespace segnav::sim::nav {
namespace {

constexpr float kRadius = 0.18f;

float distance(const NavGrid& grid, const Eigen::Vector3f& from, const Eigen::Vector3f& goal) {
  return point_goal_field(grid, goal).distance(from);
}

TEST(Geodesic, LCorridorMatchesTheAnalyticPathWithinOneCell) {
  // Corner placed so that the grid's clearance is the radius (see test::l_corridor).
  const NavGrid grid(test::l_corridor(2.99f, 1.01f), AgentSpec{});
  const Eigen::Vector3f a(0.5f, 0.f, 0.5f), b(3.5f, 0.f, 3.5f);
  const float expected = test::wrap_ccw({0.5f, 0.5f}, {2.99f, 1.01f}, {3.5f, 3.5f}, kRadius);
  EXPECT_NEAR(distance(grid, a, b), expected, grid.cell_size());
  EXPECT_NEAR(distance(grid, b, a), expected, grid.cell_size());
  // Along one leg the path is straight, in a direction off the grid axes.
  const Eigen::Vector3f c(3.3f, 0.f, 0.3f), d(3.7f, 0.f, 3.7f);
  EXPECT_NEAR(distance(grid, c, d), (d - c).norm(), 0.01f);
}

TEST(Geodesic, LCorridorOnCellBordersIsWithinTheClearanceRounding) {
  // Worst case: the last free centres are 4.5 cm beyond the radius, and the path turns 1.3 rad
  // around the corner, so it may be 1.3 x 4.5 cm longer than for an exact disk.
  const NavGrid grid(test::l_corridor(), AgentSpec{});
  const float expected = test::wrap_ccw({0.5f, 0.5f}, {3.f, 1.f}, {3.5f, 3.5f}, kRadius);
  const float d = distance(grid, {0.5f, 0.f, 0.5f}, {3.5f, 0.f, 3.5f});
  EXPECT_GE(d, expected - 0.01f);
  EXPECT_LE(d, expected + 2 * grid.cell_size());
}

TEST(Geodesic, RoomWithOneDoorMatchesTheAnalyticPathWithinOneCell) {
  const NavGrid grid(test::two_rooms(1.f, 4.91f, 5.09f, 1.99f), AgentSpec{});
  // Straight through the door at 26.6° to the grid.
  const Eigen::Vector3f a(2.f, 0.f, 1.f), b(8.f, 0.f, 4.f);
  EXPECT_NEAR(distance(grid, a, b), (b - a).norm(), 0.01f);
  // Below the door on both sides: up around the jamb end and down again.
  const Eigen::Vector3f c(4.f, 0.f, 0.5f), d(6.f, 0.f, 0.5f);
  const float expected =
      test::wrap_jamb({4.f, 0.5f}, {4.91f, 1.99f}, {5.09f, 1.99f}, {6.f, 0.5f}, kRadius);
  EXPECT_NEAR(distance(grid, c, d), expected, grid.cell_size());
  EXPECT_NEAR(distance(grid, d, c), expected, grid.cell_size());
  // Same room: a straight line.
  const Eigen::Vector3f e(0.7f, 0.f, 4.1f);
  EXPECT_NEAR(distance(grid, a, e), (e - a).norm(), 0.01f);
}

TEST(Geodesic, DoorOnCellBordersIsWithinTheClearanceRounding) {
  const NavGrid grid(test::two_rooms(), AgentSpec{});
  const float expected = test::wrap_jamb({4.f, 0.5f}, {4.9f, 2.f}, {5.1f, 2.f}, {6.f, 0.5f}, kRadius);
  const float d = distance(grid, {4.f, 0.f, 0.5f}, {6.f, 0.f, 0.5f});
  EXPECT_GE(d, expected - 0.01f);
  EXPECT_LE(d, expected + 2.3f * 0.045f + 0.01f);  // 2 x 1.13 rad of turning, 4.5 cm rounding
}

TEST(Geodesic, UnreachableGoalIsInfinity) {
  const NavGrid grid(test::two_rooms(0.f), AgentSpec{});  // no door
  const Eigen::Vector3f a(2.f, 0.f, 1.f), b(8.f, 0.f, 4.f);
  const DistanceField field = point_goal_field(grid, b);
  EXPECT_TRUE(std::isinf(field.distance(a)));
  EXPECT_FALSE(field.reachable(grid.cell_index(a)));
  EXPECT_TRUE(std::isinf(field.distance({-50.f, 0.f, 0.f})));  // off the grid
  EXPECT_TRUE(std::isfinite(field.distance({7.f, 0.f, 3.f})));
  // No sources at all: a field of +inf, not a crash.
  EXPECT_TRUE(std::isinf(compute_distance_field(grid, std::vector<int>{}).distance(a)));
}

TEST(Geodesic, ObjectViewCellsAndDistanceToTheObject) {
  const Scene scene = test::two_rooms();
  const NavGrid grid(scene, AgentSpec{});
  const int chair = 2;  // box over [7.25, 7.75] x [0.75, 1.25]
  const auto cells = object_view_cells(grid, scene, chair, 1.0f);
  ASSERT_FALSE(cells.empty());
  for (const auto& v : cells) {
    EXPECT_TRUE(grid.is_free(v.cell));
    EXPECT_LE(v.distance, 1.0f);
    EXPECT_GE(v.distance, kRadius - 1e-4f);  // the agent cannot stand closer than its radius
  }
  const DistanceField field = object_goal_field(grid, cells);
  // From straight above the chair at 3 m: the distance to its surface is a straight 1.75 m.
  EXPECT_NEAR(field.distance({7.5f, 0.f, 3.f}), 1.75f, grid.cell_size());
  // From the left room the path goes through the door.
  EXPECT_GT(field.distance({2.f, 0.f, 1.f}), 5.f);
  EXPECT_TRUE(object_view_cells(grid, scene, chair, 0.1f).empty());  // closer than the radius
}

TEST(Geodesic, LineOfSight) {
  const NavGrid grid(test::two_rooms(), AgentSpec{});
  const int a = grid.cell_index({2.f, 0.f, 1.f});
  EXPECT_TRUE(line_of_sight(grid, a, grid.cell_index({8.f, 0.f, 4.f})));
  EXPECT_FALSE(line_of_sight(grid, a, grid.cell_index({8.f, 0.f, 1.f})));
  EXPECT_TRUE(line_of_sight(grid, a, a));
}

TEST(Geodesic, CacheComputesEachGoalOnceAndEvicts) {
  const NavGrid grid(test::two_rooms(), AgentSpec{});
  GeodesicCache cache(grid, 2);
  const Eigen::Vector3f g1(8.f, 0.f, 4.f), g2(2.f, 0.f, 4.f), g3(8.f, 0.f, 1.f);
  const Eigen::Vector3f from(2.f, 0.f, 1.f);
  const float d1 = cache.geodesic_distance(from, g1);
  EXPECT_EQ(cache.misses(), 1u);
  for (int k = 0; k < 10; ++k) EXPECT_EQ(cache.geodesic_distance(from, g1), d1);
  EXPECT_EQ(cache.misses(), 1u);
  const auto held = cache.point_field(g1);
  cache.geodesic_distance(from, g2);
  cache.geodesic_distance(from, g3);  // evicts g1 (least recently used)
  EXPECT_EQ(cache.size(), 2u);
  EXPECT_EQ(held->distance(from), d1);  // a held field outlives its eviction
  cache.geodesic_distance(from, g1);
  EXPECT_EQ(cache.misses(), 4u);
}

TEST(Geodesic, CachedAnswersEqualFreshFieldsUnderTheBenchmarksQueryMix) {
  // The benchmark's three modes (one cached goal, 16 interleaved, a new goal per query) all go
  // through GeodesicCache; whatever it keeps or evicts, each answer is the fresh field's.
  const NavGrid grid(test::two_rooms(), AgentSpec{});
  std::mt19937 rng(5);
  std::vector<Eigen::Vector3f> goals, points;
  for (int i = 0; i < 40; ++i) goals.push_back(grid.random_navigable_point(rng, grid.largest_island()));
  for (int i = 0; i < 64; ++i) points.push_back(grid.random_navigable_point(rng, grid.largest_island()));
  // (cache capacity, distinct goals): one cached goal, 16 interleaved ones, more goals than room.
  for (const auto& [capacity, distinct] : {std::pair<std::size_t, int>{256, 1}, {16, 16}, {1, 40}}) {
    GeodesicCache cache(grid, capacity);
    int checked = 0;
    for (int q = 0; q < 2000; ++q) {
      const auto& goal = goals[static_cast<std::size_t>(q % distinct)];
      const auto& from = points[static_cast<std::size_t>(q % 64)];
      const float cached = cache.geodesic_distance(from, goal);
      if (q % 97 == 0) {
        EXPECT_EQ(cached, point_goal_field(grid, goal).distance(from)) << "query " << q << ", capacity " << capacity;
        ++checked;
      }
      EXPECT_TRUE(std::isfinite(cached)) << "both points are on the main island";
    }
    EXPECT_GT(checked, 10);
  }
  // And the benchmark itself runs each mode.
  EXPECT_TRUE(std::isfinite(bench_geodesic_queries(grid, 100'000, 1, 16)));
  EXPECT_THROW(bench_geodesic_queries(grid, 10, 1, 0), Error);
}

}  // namespace
}  // namespace segnav::sim::nav
