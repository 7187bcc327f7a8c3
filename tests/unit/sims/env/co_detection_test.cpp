// Per-observation co-detections (L-sTDE's layout prior): instances count when they cover enough
// pixels, and the counts over frames are symmetric with each category's frames on the diagonal.
#include "sims/env/co_detection.h"

#include <gtest/gtest.h>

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
