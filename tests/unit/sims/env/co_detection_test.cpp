// Per-observation co-detections (L-sTDE's layout prior): instances count when they cover enough
// pixels, a predicted category map's connected regions count as detections, and the counts over
// frames are symmetric with each category's frames on the diagonal.
#include "sims/env/co_detection.h"

#include <gtest/gtest.h>

#include <cstdint>
#include <vector>

#include "tests/unit/sims/nav_test_scenes.h"

namespace segnav::sim::env {
namespace {

TEST(CoDetection, AnInstanceCountsWhenItCoversEnoughPixels) {
  const Scene scene = nav::test::two_rooms();
  render::Renderer renderer(scene, {});
  render::CameraSpec camera;
  camera.width = camera.height = 32;
  render::Frame frame;
  // In the right room, looking at the chair at (7.5, 1.0) from 2 m.
  renderer.render(camera, {{7.5f, 0.88f, 3.f}, 0.f, 0.f}, render::kOutputInstance, frame);
  const auto seen = detections_in_frame(frame, scene, 8);
  EXPECT_EQ(seen[category::kChair], 1);
  EXPECT_EQ(seen[category::kFloor], 1);
  EXPECT_EQ(seen[category::kBed], 0);
  EXPECT_EQ(detections_in_frame(frame, scene, 32 * 32 + 1)[category::kChair], 0) << "no instance covers more than the frame";
  render::Frame no_instances;
  renderer.render(camera, {{7.5f, 0.88f, 3.f}, 0.f, 0.f}, render::kOutputRgb, no_instances);
  EXPECT_THROW(detections_in_frame(no_instances, scene, 8), Error);
}

TEST(CoDetection, PredictedDetectionsCountConnectedRegions) {
  // 16 x 16 walls with two chair blocks of 5 x 4 pixels and a 2 x 2 speck (too small), and a
  // bed touching the first chair (a region of its own).
  const int side = 16;
  std::vector<std::uint8_t> map(side * side, category::kWall);
  auto fill = [&](int x0, int y0, int w, int h, std::uint8_t c) {
    for (int y = y0; y < y0 + h; ++y)
      for (int x = x0; x < x0 + w; ++x) map[static_cast<std::size_t>(y * side + x)] = c;
  };
  fill(0, 0, 5, 4, category::kChair);
  fill(8, 8, 5, 4, category::kChair);
  fill(14, 0, 2, 2, category::kChair);
  fill(5, 0, 4, 4, category::kBed);
  const auto n = detections_in_category_map(map.data(), side, side, 16);
  EXPECT_EQ(n[category::kChair], 2);
  EXPECT_EQ(n[category::kBed], 1);
  EXPECT_EQ(n[category::kWall], 1);  // one connected wall region
  EXPECT_EQ(n[category::kSofa], 0);
}

TEST(CoDetection, CountsOverFramesAreSymmetricWithEachCategorysFramesOnTheDiagonal) {
  auto task = task::TaskConfig::objectgoal();
  task.camera.width = task.camera.height = 32;
  CoDetectionRequest request;
  request.scenes = "train:2";
  request.frames_per_scene = 6;
  request.threads = 2;
  const auto result = co_detections(task, request);
  EXPECT_EQ(result.observations, 12);
  double off_diagonal = 0;
  for (int i = 0; i < kCategoryCount; ++i) {
    EXPECT_LE(result.counts[i][i], 12);
    for (int j = 0; j < kCategoryCount; ++j) {
      ASSERT_EQ(result.counts[i][j], result.counts[j][i]);
      ASSERT_LE(result.counts[i][j], std::min(result.counts[i][i], result.counts[j][j]));
      if (i != j) off_diagonal += result.counts[i][j];
    }
  }
  EXPECT_GT(result.counts[category::kWall][category::kWall], 0) << "walls are in view somewhere";
  EXPECT_GT(off_diagonal, 0) << "some categories are seen together";
  const auto json = result.to_json();
  EXPECT_EQ(json["categories"][category::kChair], "chair");
  EXPECT_EQ(json["co_detections"].size(), static_cast<std::size_t>(kCategoryCount));
}

}  // namespace
}  // namespace segnav::sim::env
