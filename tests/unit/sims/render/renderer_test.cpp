#include "sims/render/renderer.h"

#include <gtest/gtest.h>
#include <unistd.h>

#include <Eigen/Geometry>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <string>
#include <utility>
#include <vector>

#include "sims/render/flow.h"
#include "sims/render/image_io.h"
#include "sims/render/render_bench.h"
#include "sims/scene/procgen.h"

namespace segnav::sim::render {
namespace {

// One wall, the plane z = -distance facing the camera at the origin, 100 m across.
Scene wall_ahead(float distance) {
  Scene scene;
  const int wall = scene.add_instance({"wall", category::kWall, -1, {}});
  const float z = -distance;
  scene.add_quad(wall, {-50, -50, z}, {50, -50, z}, {50, 50, z}, {-50, 50, z}, {1, 1, 1});
  return scene;
}

// A room-sized box of walls around the origin with a chair-like box straight ahead.
struct TestScene {
  Scene scene;
  int wall = -1, chair = -1;
  TestScene() {
    wall = scene.add_instance({"wall_0", category::kWall, -1, {}});
    chair = scene.add_instance({"chair_0", category::kChair, -1, {}});
    // The wall plane z = -4 facing +z, spanning x, y in [-10, 10].
    scene.add_quad(wall, {-10, -10, -4}, {10, -10, -4}, {10, 10, -4}, {-10, 10, -4}, {1, 1, 1});
    // A box 2 m ahead of the camera, 0.2 m half size, centred on the view axis.
    scene.add_box(chair, {0, 0, -2}, {0.2f, 0.2f, 0.2f}, 0.f, {0.5f, 0.2f, 0.2f});
  }
};

TEST(Renderer, DepthOfAPlaneIsExactAlongTheOpticalAxis) {
  const Scene scene = wall_ahead(3.f);
  Renderer renderer(scene, {.threads = 2});
  CameraSpec spec{.width = 64, .height = 48, .hfov_deg = 90.f};
  Frame frame;
  renderer.render(spec, CameraPose{}, kOutputAll, frame);
  // Depth is along the optical axis: every pixel of a fronto-parallel plane reads 3 m.
  for (int py : {0, 10, 24, 47})
    for (int px : {0, 13, 32, 63}) EXPECT_NEAR(frame.depth[py * 64 + px], 3.f, 1e-4f) << px << "," << py;
  // Tilted camera: depth of the centre pixel is 3 / cos(pitch).
  const float pitch = 0.3f;
  renderer.render(spec, CameraPose{{0, 0, 0}, 0, pitch}, kOutputDepth, frame);
  const float expected = 3.f / std::cos(pitch);
  // The centre of a 64x48 image lies between pixels; average the four around it.
  const float centre = (frame.depth[23 * 64 + 31] + frame.depth[23 * 64 + 32] + frame.depth[24 * 64 + 31] +
                        frame.depth[24 * 64 + 32]) / 4.f;
  EXPECT_NEAR(centre, expected, 2e-3f);
}

TEST(Renderer, CategoryAndInstanceUnderTheCentreMatchTheObjectPlacedThere) {
  TestScene t;
  Renderer renderer(t.scene, {.threads = 2});
  CameraSpec spec{.width = 65, .height = 65};
  Frame frame;
  renderer.render(spec, CameraPose{}, kOutputAll, frame);
  const int centre = 32 * 65 + 32;
  EXPECT_EQ(frame.category[centre], category::kChair);
  EXPECT_EQ(frame.instance[centre], t.chair);
  EXPECT_NEAR(frame.depth[centre], 1.8f, 1e-4f);  // front face of the box
  EXPECT_EQ(frame.category[0], category::kWall);
  EXPECT_EQ(frame.instance[0], t.wall);
  // Facing away, nothing is in view.
  renderer.render(spec, CameraPose{{0, 0, 0}, static_cast<float>(M_PI), 0}, kOutputAll, frame);
  EXPECT_EQ(frame.category[centre], category::kVoid);
  EXPECT_EQ(frame.instance[centre], -1);
  EXPECT_EQ(frame.depth[centre], 0.f);
}

TEST(Renderer, NormalsOfAnAxisAlignedWallFaceTheCamera) {
  TestScene t;
  Renderer renderer(t.scene, {.threads = 1});
  CameraSpec spec{.width = 32, .height = 32};
  Frame frame;
  renderer.render(spec, CameraPose{}, kOutputAll, frame);
  const float* n = &frame.normal[0];  // corner pixel: the wall z = -4
  EXPECT_NEAR(n[0], 0.f, 1e-5f);
  EXPECT_NEAR(n[1], 0.f, 1e-5f);
  EXPECT_NEAR(n[2], 1.f, 1e-5f);
  // Turned 90 degrees left (looking along -X) at a wall x = -4: normal +X.
  Scene side;
  const int wall = side.add_instance({"wall", category::kWall, -1, {}});
  side.add_quad(wall, {-4, -10, 10}, {-4, -10, -10}, {-4, 10, -10}, {-4, 10, 10}, {1, 1, 1});
  Renderer side_renderer(side, {.threads = 1});
  side_renderer.render(spec, CameraPose{{0, 0, 0}, static_cast<float>(M_PI / 2), 0}, kOutputAll, frame);
  const float* m = &frame.normal[(16 * 32 + 16) * 3];
  EXPECT_NEAR(m[0], 1.f, 1e-5f);
  EXPECT_NEAR(m[1], 0.f, 1e-5f);
  EXPECT_NEAR(m[2], 0.f, 1e-5f);
  EXPECT_NEAR(frame.depth[16 * 32 + 16], 4.f, 1e-4f);
}

// RGB, depth, categories and instances, pixel for pixel.
void expect_same_images(const Frame& a, const Frame& b) {
  EXPECT_EQ(a.rgb, b.rgb);
  EXPECT_EQ(a.depth, b.depth);
  EXPECT_EQ(a.category, b.category);
  EXPECT_EQ(a.instance, b.instance);
}

TEST(Renderer, ThreadCountAndBatchingDoNotChangeTheImage) {
  TestScene t;
  CameraSpec spec{.width = 70, .height = 50};
  const CameraPose pose{{0.1f, 0.2f, 0.3f}, 0.2f, -0.1f};
  Renderer one(t.scene, {.threads = 1}), two(t.scene, {.threads = 2});
  Frame a, b;
  one.render(spec, pose, kOutputAll, a);
  two.render(spec, pose, kOutputAll, b);
  expect_same_images(a, b);
  std::vector<CameraPose> poses{pose, CameraPose{}, pose};
  std::vector<Frame> frames(3);
  two.render_batch(spec, poses, kOutputAll, frames);
  EXPECT_EQ(frames[0].rgb, a.rgb);
  EXPECT_EQ(frames[2].depth, a.depth);
  EXPECT_EQ(one.cast_primary_rays(spec, pose), 70 * 50);  // walls all around: every ray hits
}

TEST(Renderer, EveryOutputMatchesWhetherWrittenPacketByPacketOrRowByRow) {
  // Whole 4x4 packets without normals are written from vector registers where the CPU has
  // AVX-512; asking for normals too sends every packet through the row-by-row writes. 70 x 50
  // leaves partial packets at the right and bottom edges, which always go row by row.
  TestScene t;
  t.scene.instances[static_cast<std::size_t>(t.wall)].material.pattern = Pattern::kChecker;  // patterned RGB
  for (const CameraSpec spec : {CameraSpec{.width = 64, .height = 64}, CameraSpec{.width = 70, .height = 50}}) {
    const CameraPose pose{{0.1f, 0.2f, 0.3f}, 0.3f, -0.2f};
    Renderer renderer(t.scene, {.threads = 2});
    Frame vector_rows, scalar_rows;
    renderer.render(spec, pose, kOutputRgbDepthSemantic, vector_rows);
    renderer.render(spec, pose, kOutputAll, scalar_rows);
    expect_same_images(vector_rows, scalar_rows);
    EXPECT_GT(std::count(vector_rows.category.begin(), vector_rows.category.end(), category::kChair), 0);
  }
}

TEST(Renderer, CountingACategoryGivesTheCountOfItsRenderedPixels) {
  // Poses along a path through a furnished apartment, every category of the scene (goal objects,
  // walls, floor): the count traced through the instances' boxes equals the rendered one.
  const Scene scene = generate_apartment(7, {.rooms = 4});
  Renderer renderer(scene, {.threads = 1});
  std::vector<CategoryId> categories;
  for (const auto& instance : scene.instances)
    if (std::find(categories.begin(), categories.end(), instance.category) == categories.end())
      categories.push_back(instance.category);
  ASSERT_GT(categories.size(), 5u);
  std::int64_t seen = 0;
  for (const CameraSpec spec : {CameraSpec{.width = 64, .height = 64}, CameraSpec{.width = 30, .height = 18}})
    for (const auto& pose : bench_path(scene, 24, 0.88f)) {
      Frame frame;
      renderer.render(spec, pose, kOutputCategory, frame);
      for (CategoryId c : categories) {
        const auto rendered = std::count(frame.category.begin(), frame.category.end(), c);
        EXPECT_EQ(renderer.count_category(spec, pose, c), rendered) << "category " << int(c);
        seen += rendered;
      }
    }
  EXPECT_GT(seen, 0);
  EXPECT_EQ(renderer.count_category({.width = 8, .height = 8}, CameraPose{}, 250), 0);  // not in the scene
}

TEST(Flow, PureForwardMotionGivesAnalyticFlow) {
  const Scene scene = wall_ahead(4.f);
  Renderer renderer(scene, {.threads = 1});
  CameraSpec spec{.width = 32, .height = 32, .hfov_deg = 90.f};
  Frame frame;
  renderer.render(spec, CameraPose{}, kOutputDepth, frame);
  // Move 2 m forward: the plane is twice as close, so image offsets from the centre double.
  const FlowField flow = compute_flow(spec, CameraPose{}, frame.depth, CameraPose{{0, 0, -2}, 0, 0});
  const int px = 4, py = 20, i = py * 32 + px;
  ASSERT_TRUE(flow.valid[i]);
  EXPECT_NEAR(flow.optical[2 * i], (px + 0.5f) - 16.f, 1e-3f);
  EXPECT_NEAR(flow.optical[2 * i + 1], (py + 0.5f) - 16.f, 1e-3f);
  EXPECT_NEAR(flow.scene[3 * i + 2], -2.f, 1e-4f);  // the point came 2 m closer
  EXPECT_NEAR(flow.scene[3 * i], 0.f, 1e-4f);
}

TEST(Camera, RollZeroKeepsTheBasisAndRollStaysOrthonormal) {
  const CameraPose plain{{1, 2, 3}, 0.7f, -0.3f};
  CameraPose rolled0 = plain;
  rolled0.roll = 0.f;
  const CameraBasis a(plain), b(rolled0);
  EXPECT_EQ(a.forward, b.forward);
  EXPECT_EQ(a.right, b.right);
  EXPECT_EQ(a.up, b.up);
  // The unrolled basis as it has always been built.
  EXPECT_EQ(a.right, Eigen::Vector3f(std::cos(0.7f), 0, -std::sin(0.7f)));

  for (float roll : {0.4f, -1.1f, 2.5f}) {
    CameraPose p = plain;
    p.roll = roll;
    const CameraBasis c(p);
    EXPECT_EQ(c.forward, a.forward);  // roll turns about the optical axis
    EXPECT_NEAR(c.right.norm(), 1.f, 1e-6f);
    EXPECT_NEAR(c.up.norm(), 1.f, 1e-6f);
    EXPECT_NEAR(c.right.dot(c.up), 0.f, 1e-6f);
    EXPECT_NEAR(c.right.dot(c.forward), 0.f, 1e-6f);
    EXPECT_NEAR(c.up.dot(c.forward), 0.f, 1e-6f);
    EXPECT_NEAR(c.right.cross(c.up).dot(a.right.cross(a.up)), 1.f, 1e-5f);  // same handedness
  }
}

TEST(Camera, PositiveRollTurnsTheCameraClockwiseSeenFromBehind) {
  CameraPose p{{0, 0, 0}, 0.3f, 0.2f};
  const CameraBasis a(p);
  p.roll = static_cast<float>(M_PI / 2);
  const CameraBasis b(p);
  EXPECT_NEAR((b.up - a.right).norm(), 0.f, 1e-6f);   // the top of the image tilts to the right
  EXPECT_NEAR((b.right + a.up).norm(), 0.f, 1e-6f);
}

TEST(Flow, RollingInPlaceTurnsTheSceneAnticlockwiseAboutTheImageCentre) {
  const Scene scene = wall_ahead(4.f);
  Renderer renderer(scene, {.threads = 1});
  CameraSpec spec{.width = 32, .height = 32, .hfov_deg = 90.f};
  Frame frame;
  renderer.render(spec, CameraPose{}, kOutputDepth, frame);
  const float roll = 0.2f;
  CameraPose rolled;
  rolled.roll = roll;
  const FlowField flow = compute_flow(spec, CameraPose{}, frame.depth, rolled);
  for (const auto& [px, py] : std::vector<std::pair<int, int>>{{28, 15}, {3, 15}, {15, 5}, {24, 26}}) {
    const int i = py * 32 + px;
    ASSERT_TRUE(flow.valid[i]);
    // Image coordinates about the centre, y up: the point turns by +roll (anticlockwise) with a
    // pinhole camera of square pixels, so its new position is the old one rotated by roll.
    const float x = px + 0.5f - 16.f, y = 16.f - (py + 0.5f);
    const float x2 = std::cos(roll) * x - std::sin(roll) * y, y2 = std::sin(roll) * x + std::cos(roll) * y;
    EXPECT_NEAR(flow.optical[2 * i], x2 - x, 1e-3f) << px << "," << py;
    EXPECT_NEAR(flow.optical[2 * i + 1], -(y2 - y), 1e-3f) << px << "," << py;
    for (int k = 0; k < 3; ++k) EXPECT_TRUE(std::isfinite(flow.scene[3 * i + k]));
    EXPECT_NEAR(flow.scene[3 * i + 2], 0.f, 1e-4f);  // depth is unchanged by a roll
  }
  // A pixel right of the centre moves up.
  EXPECT_LT(flow.optical[2 * (15 * 32 + 28) + 1], -1.f);
}

}  // namespace
TEST(Flow, FlowFilesHoldTheValuesAndTheImagesShowOnlyValidPixels) {
  FlowField flow;
  flow.width = 2;
  flow.height = 1;
  flow.optical = {3.f, -4.f, 9.f, 9.f};
  flow.scene = {0.5f, -1.f, 0.f, 2.f, 2.f, 2.f};
  flow.valid = {1, 0};
  const auto colour = optical_flow_image(flow);
  EXPECT_EQ(colour.at<cv::Vec3b>(0, 1), cv::Vec3b(0, 0, 0)) << "an undefined pixel is black";
  const auto c = colour.at<cv::Vec3b>(0, 0);
  EXPECT_EQ(std::min({c[0], c[1], c[2]}), 0) << "the largest flow is fully saturated";
  EXPECT_EQ(std::max({c[0], c[1], c[2]}), 255);
  const auto scene = scene_flow_image(flow, 1.f);
  EXPECT_EQ(scene.at<cv::Vec3b>(0, 0), cv::Vec3b(128, 0, 191)) << "BGR of z 0, y -1, x 0.5";
  EXPECT_EQ(scene.at<cv::Vec3b>(0, 1), cv::Vec3b(0, 0, 0));

  const auto dir = std::filesystem::temp_directory_path() / ("segnav_flow_" + std::to_string(::getpid()));
  const auto written = write_flow_images(flow, dir.string());
  EXPECT_EQ(written.size(), 4u);
  std::ifstream in(dir / "flow.flo", std::ios::binary);
  const std::string flo((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  ASSERT_EQ(flo.size(), 12u + 8u * 2u);
  float magic, u1;
  std::int32_t w, h;
  std::memcpy(&magic, flo.data(), 4);
  std::memcpy(&w, flo.data() + 4, 4);
  std::memcpy(&h, flo.data() + 8, 4);
  std::memcpy(&u1, flo.data() + 12 + 8, 4);
  EXPECT_EQ(magic, 202021.25f);  // Middlebury's "PIEH"
  EXPECT_EQ(w, 2);
  EXPECT_EQ(h, 1);
  EXPECT_EQ(u1, 9.f);  // stored as computed: the reader decides what is valid
  std::ifstream pfm(dir / "scene_flow.pfm", std::ios::binary);
  std::string line;
  std::getline(pfm, line);
  EXPECT_EQ(line, "PF");
  std::filesystem::remove_all(dir);
}

}  // namespace segnav::sim::render
