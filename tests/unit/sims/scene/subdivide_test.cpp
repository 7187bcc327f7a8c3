// Scan-scale scenes: subdivision keeps every surface, label and colour where it was (the same
// frame, pixel for pixel in the labels), shares edge midpoints, and a million-triangle house
// builds and renders within a stated memory budget.
#include <gtest/gtest.h>

#include <cmath>
#include <iostream>

#include "sims/core/check.h"
#include "sims/render/render_bench.h"
#include "sims/render/renderer.h"
#include "sims/scene/procgen.h"
#include "sims/scene/subdivide.h"

namespace segnav::sim {
namespace {

TEST(Subdivide, FourTimesTheTrianglesTheSameFrameAndSharedMidpoints) {
  const Scene scene = generate_preset("apartment", 2, 3);
  const Scene fine = subdivided(scene, 2);
  EXPECT_EQ(fine.triangle_count(), 16 * scene.triangle_count());
  EXPECT_EQ(fine.triangle_instance.size(), fine.triangle_count());
  // Midpoints are shared by the triangles on both sides of an edge: twice over, a triangle
  // alone gains 3 + 9 vertices, and fewer where it shares an edge; copied per triangle, 3 + 12.
  EXPECT_LE(fine.positions.size(), scene.positions.size() + 12 * scene.triangle_count());
  fine.validate("subdivided");
  render::Renderer coarse_renderer(scene), fine_renderer(fine);
  render::CameraSpec spec;
  spec.width = spec.height = 64;
  render::CameraPose pose;
  const Room& room = scene.rooms.front();
  pose.position = {room.min_xz.x() + 0.8f, 0.88f, room.min_xz.y() + 0.8f};
  pose.yaw = 0.7f;
  render::Frame a, b;
  coarse_renderer.render(spec, pose, render::kOutputRgbDepthSemantic, a);
  fine_renderer.render(spec, pose, render::kOutputRgbDepthSemantic, b);
  int different_labels = 0, different_colours = 0, hits = 0;
  double depth_worst = 0;
  for (std::size_t p = 0; p < a.category.size(); ++p) {
    hits += a.depth[p] > 0;
    different_labels += a.category[p] != b.category[p];
    depth_worst = std::max(depth_worst, static_cast<double>(std::fabs(a.depth[p] - b.depth[p])));
    int worst = 0;
    for (int c = 0; c < 3; ++c) worst = std::max(worst, std::abs(int(a.rgb[3 * p + c]) - int(b.rgb[3 * p + c])));
    different_colours += worst > 2;
  }
  EXPECT_GT(hits, 64 * 64 / 2) << "the pose sees the room";
  // A ray along an edge between two objects may land on either side: a few pixels at most.
  EXPECT_LE(different_labels, 8);
  EXPECT_LE(different_colours, 8);
  EXPECT_LT(depth_worst, 1e-3);
  EXPECT_THROW(subdivided(scene, 9), segnav::Error);
}

TEST(Subdivide, AMillionTriangleHouseBuildsAndRendersWithinItsMemoryBudget) {
  const double before = render::resident_mb();
  const Scene house = subdivided(generate_preset("house", 0, 0), 3);
  ASSERT_GE(house.triangle_count(), 1'000'000u);
  render::Renderer renderer(house);
  render::CameraSpec spec;
  spec.width = spec.height = 128;
  render::CameraPose pose;
  const Room& room = house.rooms.front();
  pose.position = {room.min_xz.x() + 1.f, 0.88f, room.min_xz.y() + 1.f};
  render::Frame frame;
  renderer.render(spec, pose, render::kOutputRgbDepthSemantic, frame);
  int hits = 0;
  for (float d : frame.depth) hits += d > 0;
  EXPECT_GT(hits, 128 * 128 / 2);
  // The budget for 1.6M triangles as a scene, Embree's BVH and the shading tables: 512 MiB
  // (measured 308; docs/results/benchmarks.md).
  const double used = render::peak_resident_mb() - before;
  std::cout << house.triangle_count() << " triangles: " << used << " MiB over the test's start\n";
  EXPECT_LT(used, 512.0);
}

}  // namespace
}  // namespace segnav::sim
