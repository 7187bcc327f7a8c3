// Tests sims/nav/nav_grid: floor detection, body clearance, erosion, islands, snapping, errors.
#include "sims/nav/nav_grid.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <random>

#include "tests/unit/sims/nav_test_scenes.h"

namespace segnav::sim::nav {
namespace {

using ::testing::HasSubstr;
using test::add_floor;
using test::add_wall;

TEST(NavGrid, LCorridorFreeSpaceIsTheCorridorLessTheRadius) {
  const NavGrid grid(test::l_corridor(), AgentSpec{});
  EXPECT_TRUE(grid.is_navigable({0.5f, 0.f, 0.5f}));
  EXPECT_TRUE(grid.is_navigable({3.5f, 0.f, 3.5f}));
  EXPECT_TRUE(grid.is_navigable({3.5f, 0.f, 0.5f}));
  EXPECT_FALSE(grid.is_navigable({1.5f, 0.f, 2.5f}));    // inside the block
  EXPECT_FALSE(grid.is_navigable({1.5f, 0.f, 0.1f}));    // disk would overlap the south wall
  EXPECT_FALSE(grid.is_navigable({3.1f, 0.f, 2.0f}));    // ... the block's east face
  EXPECT_TRUE(grid.is_navigable({1.5f, 0.f, 0.25f}));    // 0.25 m clear of the wall
  EXPECT_FALSE(grid.is_navigable({0.5f, 1.f, 0.5f}));    // far above the floor
  // The block's inside (behind walls taller than the agent) is not free space.
  EXPECT_EQ(grid.island_count(), 1);
  EXPECT_TRUE(grid.is_reachable({0.5f, 0.f, 0.5f}, {3.5f, 0.f, 3.5f}));
}

TEST(NavGrid, CellWorldRoundTrip) {
  const NavGrid grid(test::l_corridor(), AgentSpec{});
  const Eigen::Vector3f p(1.234f, 0.f, 0.567f);
  const Eigen::Vector2i c = grid.world_to_cell(p);
  const Eigen::Vector3f centre = grid.cell_to_world(c);
  EXPECT_LE(std::abs(centre.x() - p.x()), 0.5f * grid.cell_size() + 1e-5f);
  EXPECT_LE(std::abs(centre.z() - p.z()), 0.5f * grid.cell_size() + 1e-5f);
  EXPECT_EQ(grid.world_to_cell(centre), c);
  EXPECT_EQ(grid.cell_index(p), grid.index(c.x(), c.y()));
  EXPECT_FLOAT_EQ(centre.y(), 0.f);
  EXPECT_EQ(grid.cell_index({-100.f, 0.f, 0.f}), -1);
  EXPECT_EQ(static_cast<int>(grid.free_mask().size()), grid.width() * grid.height());
}

TEST(NavGrid, SnapPointFindsNearestFreeCell) {
  const NavGrid grid(test::l_corridor(), AgentSpec{});
  const Eigen::Vector3f inside_wall(2.f, 0.f, 1.5f);  // 0.5 m into the block above leg A
  const Eigen::Vector3f s = grid.snap_point(inside_wall);
  EXPECT_TRUE(grid.is_navigable(s));
  // The nearest free space is leg A, below the block face z = 1 by at least the radius.
  EXPECT_NEAR(s.x(), 2.f, 0.05f);
  EXPECT_LT(s.z(), 1.f - 0.18f + 1e-4f);
  EXPECT_GT(s.z(), 1.f - 0.18f - 2 * grid.cell_size());
  // A free point snaps to its own cell.
  const Eigen::Vector3f f(0.5f, 0.f, 0.5f);
  EXPECT_EQ(grid.cell_index(grid.snap_point(f)), grid.cell_index(f));
}

TEST(NavGrid, RandomPointsAreNavigableAndInTheIsland) {
  const NavGrid grid(test::two_rooms(), AgentSpec{});
  std::mt19937 rng(7);
  for (int k = 0; k < 200; ++k) {
    const Eigen::Vector3f p = grid.random_navigable_point(rng, grid.largest_island());
    EXPECT_TRUE(grid.is_navigable(p));
    EXPECT_EQ(grid.island_of(p), grid.largest_island());
  }
}

TEST(NavGrid, LowObstaclesAreClimbedAndTablesBlock) {
  Scene s;
  add_floor(s, 0.f, 0.f, 6.f, 3.f);
  const int stuff = s.add_instance({"stuff", category::kObjects, -1, {}});
  add_wall(s, stuff, 1.f, 1.f, 2.f, 2.f, 0.1f);   // a 10 cm platform: climbable
  add_wall(s, stuff, 3.f, 1.f, 4.f, 2.f, 0.75f);  // a table-height block
  // A ceiling 2.5 m up is above the agent and blocks nothing.
  const int ceiling = s.add_instance({"ceiling", category::kCeiling, -1, {}});
  s.add_quad(ceiling, {0, 2.5f, 0}, {6, 2.5f, 0}, {6, 2.5f, 3}, {0, 2.5f, 3}, test::kGrey);
  const NavGrid grid(s, AgentSpec{});
  const int platform = grid.cell_index({1.5f, 0.f, 1.5f});
  EXPECT_TRUE(grid.is_free(platform));
  EXPECT_NEAR(grid.floor_y(platform), 0.1f, 1e-5f);
  EXPECT_FALSE(grid.is_free(grid.cell_index({3.5f, 0.f, 1.5f})));
  EXPECT_TRUE(grid.is_free(grid.cell_index({5.f, 0.f, 1.5f})));
}

TEST(NavGrid, NoFloorSaysWhichHeightsWereSeen) {
  Scene s;
  const int shelf = s.add_instance({"shelf", category::kShelving, -1, {}});
  add_wall(s, shelf, 0.f, 0.f, 2.f, 2.f, 1.5f, 1.f);  // a slab floating 1.0..1.5 m up
  try {
    NavGrid grid(s, AgentSpec{});
    FAIL() << "expected segnav::Error";
  } catch (const Error& e) {
    EXPECT_THAT(e.what(), HasSubstr("no floor"));
    EXPECT_THAT(e.what(), HasSubstr("1.5"));
    EXPECT_THAT(e.what(), HasSubstr("floor_height"));
  }
  // The same slab is a floor when asked for it.
  AgentSpec upstairs;
  upstairs.floor_height = 1.5f;
  EXPECT_NO_THROW(NavGrid(s, upstairs));
}

TEST(NavGrid, SceneWithoutUpwardSurfacesSaysSo) {
  Scene s;
  const int wall = s.add_instance({"wall", category::kWall, -1, {}});
  s.add_quad(wall, {0, 0, 0}, {1, 0, 0}, {1, 1, 0}, {0, 1, 0}, test::kGrey);  // vertical
  EXPECT_THAT([&] { NavGrid grid(s, AgentSpec{}); },
              ::testing::ThrowsMessage<Error>(HasSubstr("no upward-facing surface")));
}

TEST(NavGrid, AgentTooWideForTheDoorSplitsTheRooms) {
  const Scene s = test::two_rooms(0.5f);  // a 0.5 m door
  AgentSpec wide;
  wide.radius = 0.3f;
  const NavGrid grid(s, wide);
  EXPECT_EQ(grid.island_count(), 2);
  EXPECT_FALSE(grid.is_reachable({2.5f, 0.f, 2.5f}, {7.5f, 0.f, 2.5f}));
  AgentSpec slim;
  slim.radius = 0.2f;
  EXPECT_TRUE(NavGrid(s, slim).is_reachable({2.5f, 0.f, 2.5f}, {7.5f, 0.f, 2.5f}));
}

TEST(NavGrid, AgentTooWideForEverythingSaysTheRadius) {
  AgentSpec huge;
  huge.radius = 3.f;
  try {
    NavGrid grid(test::two_rooms(), huge);
    FAIL() << "expected segnav::Error";
  } catch (const Error& e) {
    EXPECT_THAT(e.what(), HasSubstr("radius 3.0"));
    EXPECT_THAT(e.what(), HasSubstr("erodes all"));
  }
}

TEST(NavGrid, LowCeilingBlocksEverything) {
  Scene s;
  add_floor(s, 0.f, 0.f, 3.f, 3.f);
  const int lid = s.add_instance({"lid", category::kCeiling, -1, {}});
  s.add_quad(lid, {0, 0.5f, 0}, {3, 0.5f, 0}, {3, 0.5f, 3}, {0, 0.5f, 3}, test::kGrey);
  EXPECT_THAT([&] { NavGrid grid(s, AgentSpec{}); },
              ::testing::ThrowsMessage<Error>(HasSubstr("low ceiling")));
}

}  // namespace
}  // namespace segnav::sim::nav
