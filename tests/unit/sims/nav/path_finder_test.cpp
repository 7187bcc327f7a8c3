// Tests sims/nav/path_finder: shortest paths, collision-checked steps with and without sliding,
// object distances, unreachable goals.
#include "sims/nav/path_finder.h"

#include <gtest/gtest.h>

#include <cmath>

#include "tests/unit/sims/nav_test_scenes.h"

namespace segnav::sim::nav {
namespace {

float polyline_length(const std::vector<Eigen::Vector3f>& points) {
  float length = 0.f;
  for (std::size_t k = 1; k < points.size(); ++k) length += (points[k] - points[k - 1]).norm();
  return length;
}

// Every point of every segment is navigable (sampled every centimetre).
bool segments_are_free(const NavGrid& grid, const std::vector<Eigen::Vector3f>& points) {
  for (std::size_t k = 1; k < points.size(); ++k) {
    const int n = std::max(1, static_cast<int>((points[k] - points[k - 1]).norm() / 0.01f));
    for (int s = 0; s <= n; ++s) {
      const Eigen::Vector3f p = points[k - 1] + (points[k] - points[k - 1]) * (float(s) / float(n));
      if (!grid.is_free(grid.cell_index(p))) return false;
    }
  }
  return true;
}

TEST(PathFinder, LCorridorPathBendsAtTheCorner) {
  const PathFinder pf(test::l_corridor());
  const Eigen::Vector3f a(0.5f, 0.f, 0.5f), b(3.5f, 0.f, 3.5f);
  const ShortestPath path = pf.find_path(a, b);
  ASSERT_TRUE(path.found());
  EXPECT_EQ(path.points.front(), a);
  EXPECT_NEAR((path.points.back() - b).norm(), 0.f, 1e-5f);
  EXPECT_LE(path.points.size(), 6u);  // start, a few corner points, goal
  EXPECT_TRUE(segments_are_free(pf.grid(), path.points));
  EXPECT_NEAR(polyline_length(path.points), path.geodesic_distance, pf.grid().cell_size());
  EXPECT_FLOAT_EQ(path.geodesic_distance, pf.geodesic_distance(a, b));
  // The path passes the inner corner (3, 1) at about the agent radius.
  float closest = 1e9f;
  for (const auto& p : path.points)
    closest = std::min(closest, (Eigen::Vector2f(p.x(), p.z()) - Eigen::Vector2f(3.f, 1.f)).norm());
  EXPECT_LT(closest, 0.18f + 3 * pf.grid().cell_size());
}

TEST(PathFinder, StraightPathIsTwoPoints) {
  const PathFinder pf(test::two_rooms());
  const ShortestPath path = pf.find_path({2.f, 0.f, 1.f}, {8.f, 0.f, 4.f});
  ASSERT_TRUE(path.found());
  EXPECT_EQ(path.points.size(), 2u);
}

TEST(PathFinder, UnreachableGoalGivesNoPathAndInfinity) {
  const PathFinder pf(test::two_rooms(0.f));
  const Eigen::Vector3f a(2.f, 0.f, 1.f), b(8.f, 0.f, 4.f);
  const ShortestPath path = pf.find_path(a, b);
  EXPECT_FALSE(path.found());
  EXPECT_TRUE(std::isinf(path.geodesic_distance));
  EXPECT_TRUE(std::isinf(pf.geodesic_distance(a, b)));
  EXPECT_TRUE(std::isinf(pf.geodesic_distance_to_object(a, 2)));
  EXPECT_TRUE(std::isfinite(pf.geodesic_distance_to_object({8.f, 0.f, 4.f}, 2)));
}

TEST(PathFinder, OffGridPointsAreMeasuredFromTheirNearestFreeCell) {
  const PathFinder pf(test::two_rooms());
  const Eigen::Vector3f in_wall(5.f, 0.f, 1.f), goal(2.f, 0.f, 1.f);
  const float d = pf.geodesic_distance(in_wall, goal);
  EXPECT_TRUE(std::isfinite(d));
  EXPECT_GT(d, 3.f);
}

TEST(PathFinder, TryStepStopsAtWallsWithoutSliding) {
  const PathFinder pf(test::two_rooms());
  // Straight at the middle wall (x = 4.9) below the door.
  const Eigen::Vector3f from(4.f, 0.f, 1.f), to(6.f, 0.f, 1.f);
  bool collided = false;
  const Eigen::Vector3f p = pf.try_step(from, to, false, &collided);
  EXPECT_TRUE(collided);
  EXPECT_TRUE(pf.is_navigable(p));
  EXPECT_LT(p.x(), 4.9f - 0.18f + pf.grid().cell_size());
  EXPECT_GT(p.x(), 4.9f - 0.18f - 2 * pf.grid().cell_size());
  EXPECT_NEAR(p.z(), 1.f, 1e-5f);
  // A free step is not a collision and ends where asked.
  const Eigen::Vector3f q = pf.try_step(from, {3.f, 0.f, 1.5f}, false, &collided);
  EXPECT_FALSE(collided);
  EXPECT_NEAR((q - Eigen::Vector3f(3.f, 0.f, 1.5f)).norm(), 0.f, 1e-5f);
}

TEST(PathFinder, TryStepSlidesAlongWalls) {
  const PathFinder pf(test::two_rooms());
  // Diagonally into the middle wall: the x motion is blocked, the z motion goes on.
  const Eigen::Vector3f from(4.6f, 0.f, 0.6f), to(5.1f, 0.f, 1.1f);
  bool collided = false;
  const Eigen::Vector3f slid = pf.try_step(from, to, true, &collided);
  EXPECT_TRUE(collided);
  EXPECT_TRUE(pf.is_navigable(slid));
  EXPECT_LT(slid.x(), 4.9f - 0.18f + pf.grid().cell_size());
  EXPECT_GT(slid.z(), 1.05f);  // kept (nearly) all of the 0.5 m along the wall
  const Eigen::Vector3f stuck = pf.try_step(from, to, false, &collided);
  EXPECT_LT(stuck.z(), slid.z() - 0.2f);
}

TEST(PathFinder, TryStepNeverCrossesAWall) {
  const PathFinder pf(test::two_rooms());
  for (float z : {0.5f, 1.f, 1.5f, 3.5f, 4.5f}) {
    for (bool slide : {false, true}) {
      const Eigen::Vector3f p = pf.try_step({4.f, 0.f, z}, {6.f, 0.f, z + 0.3f}, slide);
      EXPECT_LT(p.x(), 4.9f) << "z " << z << " slide " << slide;
    }
  }
  // Through the door it passes.
  const Eigen::Vector3f through = pf.try_step({4.f, 0.f, 2.5f}, {6.f, 0.f, 2.5f}, false);
  EXPECT_NEAR(through.x(), 6.f, 1e-5f);
}

TEST(PathFinder, DistanceToObject) {
  const PathFinder pf(test::two_rooms());
  // Chair box [7.25, 7.75] x [0.75, 1.25]; from (7.5, 3) its surface is 1.75 m away.
  EXPECT_NEAR(pf.geodesic_distance_to_object({7.5f, 0.f, 3.f}, 2), 1.75f, pf.grid().cell_size());
  const auto cells = pf.object_view_cells(2);
  EXPECT_FALSE(cells.empty());
}

}  // namespace
}  // namespace segnav::sim::nav
