#include "sims/dataset/downstream_data.h"

#include <gtest/gtest.h>
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <functional>
#include <filesystem>
#include <fstream>
#include <map>
#include <memory>
#include <nlohmann/json.hpp>
#include <random>

#include "sims/core/check.h"
#include "sims/env/scene_library.h"
#include "sims/render/renderer.h"
#include "sims/scene/categories.h"
#include "tests/support/error_of.h"

namespace segnav::sim::dataset {
namespace {

namespace fs = std::filesystem;
using test::error_of;

constexpr float kDeg = static_cast<float>(M_PI) / 180.f;

std::string read_bytes(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
}

void write_bytes(const fs::path& p, const std::string& bytes) {
  std::ofstream(p, std::ios::binary | std::ios::trunc) << bytes;
}

// ---- pose labels ----

TEST(PoseLabels, EveryClassRoundTripsThroughItsMotion) {
  for (int label = 0; label < kPoseClasses; ++label) {
    const auto m = pose_class_motion(label);
    EXPECT_EQ(pose_motion_class(m), label);
    for (float v : {m.x, m.y, m.z}) EXPECT_FLOAT_EQ(std::abs(v), kPoseStepM);
    for (float v : {m.yaw, m.pitch, m.roll}) EXPECT_FLOAT_EQ(std::abs(v), kPoseStepDeg * kDeg);
    EXPECT_EQ(pose_class_bits(label).size(), 6u);
  }
  EXPECT_EQ(pose_motion_class({}), 0);  // zero counts as the negative step
  EXPECT_EQ(pose_motion_class({1, 1, 1, 1, 1, 1}), 63);
  EXPECT_NE(error_of([] { pose_class_motion(64); }).find("0..63, got 64"), std::string::npos);
  EXPECT_NE(error_of([] { pose_class_bits(-1); }).find("0..63, got -1"), std::string::npos);
}

TEST(PoseLabels, ThePapersExampleReadsXYZYawPitchRollFromTheHighBit) {
  const int label = 0b010100;
  EXPECT_EQ(pose_class_bits(label), "010100");
  const auto m = pose_class_motion(label);
  EXPECT_FLOAT_EQ(m.x, -0.3f);
  EXPECT_FLOAT_EQ(m.y, 0.3f);
  EXPECT_FLOAT_EQ(m.z, -0.3f);
  EXPECT_FLOAT_EQ(m.yaw, 15 * kDeg);
  EXPECT_FLOAT_EQ(m.pitch, -15 * kDeg);
  EXPECT_FLOAT_EQ(m.roll, -15 * kDeg);
}

TEST(PoseLabels, ApplyMotionMovesInTheFirstCamerasFrame) {
  const render::CameraPose first{{1, 0.9f, -2}, 0.7f, 0.f};
  const RelativeMotion m{0.3f, -0.3f, 0.3f, 0.1f, -0.2f, 0.25f};
  const auto second = apply_motion(first, m);
  const auto in_first = render::world_to_camera(render::CameraBasis(first), second.position);
  EXPECT_NEAR(in_first.x(), 0.3f, 1e-6f);
  EXPECT_NEAR(in_first.y(), -0.3f, 1e-6f);
  EXPECT_NEAR(in_first.z(), 0.3f, 1e-6f);
  EXPECT_FLOAT_EQ(second.yaw, 0.8f);
  EXPECT_FLOAT_EQ(second.pitch, -0.2f);
  EXPECT_FLOAT_EQ(second.roll, 0.25f);
  // Yaw 0 looks along -Z: a forward step goes to -Z, a right step to +X.
  const auto ahead = apply_motion(render::CameraPose{}, {0.3f, 0, 0.3f});
  EXPECT_NEAR((ahead.position - Eigen::Vector3f(0.3f, 0, -0.3f)).norm(), 0.f, 1e-6f);
}

// ---- targets against analytic cases ----

// A wall at z = -4 facing +z; the camera at the origin looks at it square on.
struct WallScene {
  Scene scene;
  std::unique_ptr<render::Renderer> renderer;
  render::CameraSpec spec{.width = 16, .height = 16, .hfov_deg = 90.f, .near_m = 0.01f, .far_m = 10.f};
  WallScene() {
    const int wall = scene.add_instance({"wall", category::kWall, -1, {}});
    scene.add_quad(wall, {-50, -50, -4}, {50, -50, -4}, {50, 50, -4}, {-50, 50, -4}, {1, 1, 1});
    renderer = std::make_unique<render::Renderer>(scene, render::RendererConfig{.threads = 1});
  }
  render::Frame render(const render::CameraPose& pose) {
    render::Frame f;
    renderer->render(spec, pose, render::kOutputDepth | render::kOutputNormal, f);
    return f;
  }
};

TEST(MotionTargets, SidewaysStepShiftsTheImageByFocalTimesStepOverDepth) {
  WallScene w;
  const auto depth = w.render({}).depth;
  DownstreamSample s;
  const float tx = 0.1f;
  set_motion_targets(w.spec, {}, depth, {{tx, 0, 0}, 0, 0}, s);
  const float focal = 8.f / std::tan(45 * kDeg);  // pixels
  for (int i = 0; i < 16 * 16; ++i) {
    ASSERT_EQ(s.valid[i], 1);
    EXPECT_NEAR(s.optical_flow[2 * i], -focal * tx / 4.f * 2.f / 16.f, 1e-5f);  // NDC
    EXPECT_NEAR(s.optical_flow[2 * i + 1], 0.f, 1e-5f);
    EXPECT_NEAR(s.scene_flow[3 * i], -tx, 1e-5f);
    EXPECT_NEAR(s.scene_flow[3 * i + 1], 0.f, 1e-5f);
    EXPECT_NEAR(s.scene_flow[3 * i + 2], 0.f, 1e-5f);
  }
}

TEST(MotionTargets, ForwardStepPushesTheImageAwayFromTheCentre) {
  WallScene w;
  const auto depth = w.render({}).depth;
  DownstreamSample s;
  const float step = 1.f;
  set_motion_targets(w.spec, {}, depth, {{0, 0, -step}, 0, 0}, s);
  for (int py = 0; py < 16; ++py)
    for (int px = 0; px < 16; ++px) {
      const int i = py * 16 + px;
      // NDC offsets from the centre scale by depth / (depth - step).
      const float x = (px + 0.5f) / 8.f - 1.f, y = (py + 0.5f) / 8.f - 1.f;
      EXPECT_NEAR(s.optical_flow[2 * i], std::clamp(x * (4.f / 3.f - 1.f), -1.f, 1.f), 1e-5f);
      EXPECT_NEAR(s.optical_flow[2 * i + 1], std::clamp(y * (4.f / 3.f - 1.f), -1.f, 1.f), 1e-5f);
      EXPECT_NEAR(s.scene_flow[3 * i + 2], -step, 1e-5f);
    }
  // A step past the clip range: flows are clipped to [-1, 1].
  set_motion_targets(w.spec, {}, depth, {{0, 0, -3.5f}, 0, 0}, s);
  EXPECT_FLOAT_EQ(s.scene_flow[2], -1.f);
  EXPECT_FLOAT_EQ(s.optical_flow[0], -1.f);  // the top-left pixel leaves the image far to the left
}

TEST(GeometryTargets, AWallSeenAtAnAngleHasItsNormalInTheCameraFrame) {
  WallScene w;
  const render::CameraPose pose{{0, 0, 0}, 0.3f, 0.f};
  DownstreamSample s;
  set_geometry_targets(w.render(pose), pose, 5.f, s);
  const int centre = 8 * 16 + 8;
  ASSERT_EQ(s.valid[centre], 1);
  // The wall's normal (+z) seen from a camera turned left by 0.3: it leans to the camera's left
  // (x = -sin 0.3) and points towards the camera (z = cos 0.3).
  EXPECT_NEAR(s.normal[3 * centre], -std::sin(0.3f), 1e-5f);
  EXPECT_NEAR(s.normal[3 * centre + 1], 0.f, 1e-5f);
  EXPECT_NEAR(s.normal[3 * centre + 2], std::cos(0.3f), 1e-5f);
  // Depth along the optical axis, divided by depth_max.
  const auto frame = w.render(pose);
  EXPECT_NEAR(s.depth[centre], frame.depth[centre] / 5.f, 1e-6f);
  set_geometry_targets(frame, pose, 2.f, s);
  EXPECT_FLOAT_EQ(s.depth[centre], 1.f);  // farther than depth_max: clipped
}

// ---- datasets ----

// One tiny dataset of each kind, written at 1 and at 2 threads (scene loading dominates the time).
class DownstreamDatasetTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    std::random_device rd;
    root_ = new fs::path(fs::temp_directory_path() /
                         ("segnav_downstream_" + std::to_string(::getpid()) + "_" + std::to_string(rd())));
    for (auto kind : {DownstreamKind::kPose, DownstreamKind::kGeometry, DownstreamKind::kMotion})
      for (int threads : {1, 2}) write_downstream_dataset(request(kind, threads), dir(kind, threads).string());
    scene_ = new Scene(env::load_scene_by_id("apt_0"));
    renderer_ = new render::Renderer(*scene_, {.threads = 1});
  }
  static void TearDownTestSuite() {
    fs::remove_all(*root_);
    delete renderer_;
    delete scene_;
    delete root_;
  }

  static DownstreamRequest request(DownstreamKind kind, int threads) {
    DownstreamRequest r;
    r.kind = kind;
    r.scenes = "train:2";
    r.count = 6;
    r.width = r.height = 16;
    r.seed = 3;
    r.threads = threads;
    r.samples_per_shard = 4;  // 4 + 2
    return r;
  }
  static fs::path dir(DownstreamKind kind, int threads) {
    return *root_ / (std::string(downstream_kind_name(kind)) + std::to_string(threads));
  }
  static fs::path copy(const std::string& name) {
    const fs::path to = *root_ / name;
    fs::copy(dir(DownstreamKind::kGeometry, 1), to, fs::copy_options::recursive | fs::copy_options::overwrite_existing);
    return to;
  }
  // What apt_0 looks like from a pose, at the datasets' camera.
  static render::Frame render(const render::CameraPose& pose, std::uint32_t outputs) {
    render::Frame f;
    renderer_->render({.width = 16, .height = 16, .hfov_deg = 79.f, .near_m = 0.01f, .far_m = 10.f}, pose, outputs, f);
    return f;
  }

  static fs::path* root_;
  static Scene* scene_;
  static render::Renderer* renderer_;
};
fs::path* DownstreamDatasetTest::root_ = nullptr;
Scene* DownstreamDatasetTest::scene_ = nullptr;
render::Renderer* DownstreamDatasetTest::renderer_ = nullptr;

TEST_F(DownstreamDatasetTest, SameSeedGivesTheSameBytesAtAnyThreadCount) {
  for (auto kind : {DownstreamKind::kPose, DownstreamKind::kGeometry, DownstreamKind::kMotion}) {
    int files = 0;
    for (const auto& entry : fs::directory_iterator(dir(kind, 1))) {
      const auto name = entry.path().filename();
      EXPECT_EQ(read_bytes(entry.path()), read_bytes(dir(kind, 2) / name)) << downstream_kind_name(kind) << " " << name;
      ++files;
    }
    EXPECT_EQ(files, 3) << downstream_kind_name(kind);  // index + 2 shards
  }
  const auto index = nlohmann::json::parse(read_bytes(dir(DownstreamKind::kMotion, 1) / "index.json"));
  EXPECT_EQ(index["format"], "segnav-downstream");
  EXPECT_EQ(index["kind"], "motion");
  EXPECT_EQ(index["count"], 6);
  EXPECT_EQ(index["shards"].size(), 2u);
}

TEST_F(DownstreamDatasetTest, PosePairsAreLabelledByTheMotionBetweenTheirCameras) {
  const auto data = DownstreamDataset::open(dir(DownstreamKind::kPose, 1).string());
  ASSERT_EQ(data.size(), 6);
  EXPECT_EQ(data.kind(), DownstreamKind::kPose);
  EXPECT_EQ(data.scenes(), "train:2");
  for (int i = 0; i < data.size(); ++i) {
    const auto& s = data.sample(i);
    EXPECT_EQ(s.scene_id, i < 3 ? "apt_0" : "apt_1");  // scene by scene, in order
    ASSERT_GE(s.pose_label, 0);
    ASSERT_LT(s.pose_label, kPoseClasses);
    ASSERT_EQ(s.frames.size(), 2u);
    ASSERT_EQ(s.poses.size(), 2u);
    const auto expected = apply_motion(s.poses[0], pose_class_motion(s.pose_label));
    EXPECT_NEAR((s.poses[1].position - expected.position).norm(), 0.f, 1e-5f);
    EXPECT_FLOAT_EQ(s.poses[1].roll, expected.roll);
    EXPECT_FLOAT_EQ(s.poses[0].pitch, 0.f);
    if (s.scene_id != "apt_0") continue;
    for (int k = 0; k < 2; ++k) EXPECT_EQ(s.frames[k], render(s.poses[k], render::kOutputRgb).rgb) << i << " " << k;
  }
}

TEST_F(DownstreamDatasetTest, GeometryFramesHoldNormalisedDepthAndUnitNormals) {
  const auto data = DownstreamDataset::open(dir(DownstreamKind::kGeometry, 1).string());
  ASSERT_EQ(data.size(), 6);
  EXPECT_FLOAT_EQ(data.depth_max_m(), 5.f);
  for (int i = 0; i < data.size(); ++i) {
    const auto& s = data.sample(i);
    ASSERT_EQ(s.depth.size(), 256u);
    ASSERT_EQ(s.normal.size(), 768u);
    ASSERT_EQ(s.valid.size(), 256u);
    for (int p = 0; p < 256; ++p) {
      EXPECT_GE(s.depth[p], 0.f);
      EXPECT_LE(s.depth[p], 1.f);
      const Eigen::Vector3f n(s.normal[3 * p], s.normal[3 * p + 1], s.normal[3 * p + 2]);
      if (s.valid[p]) {
        EXPECT_GT(s.depth[p], 0.f);
        EXPECT_NEAR(n.norm(), 1.f, 1e-5f);
      } else {
        EXPECT_EQ(s.depth[p], 0.f);
        EXPECT_EQ(n.norm(), 0.f);
      }
    }
    if (s.scene_id != "apt_0") continue;
    // The stored targets are the ones the renders at the stored pose give.
    const auto frame = render(s.poses[0], render::kOutputRgb | render::kOutputDepth | render::kOutputNormal);
    DownstreamSample expected;
    set_geometry_targets(frame, s.poses[0], 5.f, expected);
    EXPECT_EQ(s.frames[0], frame.rgb);
    EXPECT_EQ(s.depth, expected.depth);
    EXPECT_EQ(s.normal, expected.normal);
    EXPECT_EQ(s.valid, expected.valid);
  }
}

TEST_F(DownstreamDatasetTest, MotionClipsMoveAtAConstantVelocityAndHoldTheirFlow) {
  const auto data = DownstreamDataset::open(dir(DownstreamKind::kMotion, 1).string());
  ASSERT_EQ(data.size(), 6);
  const auto r = request(DownstreamKind::kMotion, 1);
  for (int i = 0; i < data.size(); ++i) {
    const auto& s = data.sample(i);
    ASSERT_EQ(s.frames.size(), 4u);
    ASSERT_EQ(s.poses.size(), 5u);
    const Eigen::Vector3f v = s.poses[1].position - s.poses[0].position;
    const float turn = s.poses[1].yaw - s.poses[0].yaw;
    EXPECT_LE(v.norm(), r.clip_speed_m + 1e-5f);
    EXPECT_EQ(v.y(), 0.f);
    EXPECT_LE(std::abs(turn), r.clip_turn_deg * kDeg + 1e-5f);
    for (int k = 1; k < 5; ++k) {
      EXPECT_NEAR((s.poses[k].position - s.poses[0].position - static_cast<float>(k) * v).norm(), 0.f, 1e-4f);
      EXPECT_NEAR(s.poses[k].yaw - s.poses[0].yaw, static_cast<float>(k) * turn, 1e-5f);
    }
    int valid = 0;
    for (float f : s.optical_flow) ASSERT_TRUE(f >= -1.f && f <= 1.f);
    for (float f : s.scene_flow) ASSERT_TRUE(f >= -1.f && f <= 1.f);
    for (auto b : s.valid) valid += b;
    EXPECT_GT(valid, 128) << i;  // indoors most pixels hit something
    if (s.scene_id != "apt_0") continue;
    for (int k = 0; k < 4; ++k) EXPECT_EQ(s.frames[k], render(s.poses[k], render::kOutputRgb).rgb) << i << " " << k;
    DownstreamSample expected;
    set_motion_targets({.width = 16, .height = 16, .hfov_deg = 79.f, .near_m = 0.01f, .far_m = 10.f}, s.poses[3],
                       render(s.poses[3], render::kOutputDepth).depth, s.poses[4], expected);
    EXPECT_EQ(s.optical_flow, expected.optical_flow);
    EXPECT_EQ(s.scene_flow, expected.scene_flow);
    EXPECT_EQ(s.valid, expected.valid);
  }
}

TEST_F(DownstreamDatasetTest, DamagedFilesGiveErrorsNamingTheFile) {
  EXPECT_NE(error_of([] { DownstreamDataset::open((*root_ / "missing").string()); }).find("index.json: no such file"),
            std::string::npos);

  const auto truncated = copy("truncated");
  std::string bytes = read_bytes(truncated / "shard_00001.bin");
  write_bytes(truncated / "shard_00001.bin", bytes.substr(0, bytes.size() / 2));
  auto message = error_of([&] { DownstreamDataset::open(truncated.string()); });
  EXPECT_NE(message.find("shard_00001.bin: truncated"), std::string::npos) << message;

  const auto corrupt = copy("corrupt");
  bytes = read_bytes(corrupt / "shard_00000.bin");
  bytes[bytes.size() / 2] = static_cast<char>(~bytes[bytes.size() / 2]);
  write_bytes(corrupt / "shard_00000.bin", bytes);
  message = error_of([&] { DownstreamDataset::open(corrupt.string()); });
  EXPECT_NE(message.find("shard_00000.bin: corrupt"), std::string::npos) << message;

  const auto foreign = copy("foreign");
  bytes = read_bytes(foreign / "shard_00000.bin");
  bytes[0] = 'X';
  write_bytes(foreign / "shard_00000.bin", bytes);
  message = error_of([&] { DownstreamDataset::open(foreign.string()); });
  EXPECT_NE(message.find("shard_00000.bin"), std::string::npos) << message;

  const auto miscounted = copy("miscounted");
  auto index = nlohmann::json::parse(read_bytes(miscounted / "index.json"));
  index["shards"][1]["count"] = 3;
  index["count"] = 7;
  write_bytes(miscounted / "index.json", index.dump());
  message = error_of([&] { DownstreamDataset::open(miscounted.string()); });
  EXPECT_NE(message.find("shard_00001.bin: holds 2 samples but index.json says 3"), std::string::npos) << message;

  const auto rekinded = copy("rekinded");
  index = nlohmann::json::parse(read_bytes(rekinded / "index.json"));
  index["kind"] = "motion";
  write_bytes(rekinded / "index.json", index.dump());
  message = error_of([&] { DownstreamDataset::open(rekinded.string()); });
  EXPECT_NE(message.find("shard_00000.bin: holds kind 1 but index.json says motion"), std::string::npos) << message;

  index["kind"] = "sideways";
  write_bytes(rekinded / "index.json", index.dump());
  message = error_of([&] { DownstreamDataset::open(rekinded.string()); });
  EXPECT_NE(message.find("index.json: unknown downstream dataset kind 'sideways'"), std::string::npos) << message;

  index["kind"] = "geometry";
  index["width"] = 32;
  write_bytes(rekinded / "index.json", index.dump());
  message = error_of([&] { DownstreamDataset::open(rekinded.string()); });
  EXPECT_NE(message.find("shard_00000.bin: samples are 16x16 but index.json says 32x16"), std::string::npos) << message;

  index["width"] = 16;
  index["format"] = "segnav-seg";
  write_bytes(rekinded / "index.json", index.dump());
  message = error_of([&] { DownstreamDataset::open(rekinded.string()); });
  EXPECT_NE(message.find("index.json: format 'segnav-seg'"), std::string::npos) << message;
}

TEST(DownstreamRequest, ValidateNamesTheBadField) {
  const std::map<std::string, std::function<void(DownstreamRequest&)>> cases = {
      {"count", [](auto& r) { r.count = 0; }},
      {"width and height", [](auto& r) { r.height = 0; }},
      {"hfov_deg", [](auto& r) { r.hfov_deg = 180; }},
      {"camera_height", [](auto& r) { r.camera_height = -1; }},
      {"depth_max_m", [](auto& r) { r.depth_max_m = 0; }},
      {"clip_speed_m", [](auto& r) { r.clip_speed_m = -0.1f; }},
      {"clip_turn_deg", [](auto& r) { r.clip_turn_deg = 200; }},
      {"threads", [](auto& r) { r.threads = -1; }},
      {"samples_per_shard", [](auto& r) { r.samples_per_shard = 0; }},
      {"kind", [](auto& r) { r.kind = static_cast<DownstreamKind>(9); }},
      {"scenes", [](auto& r) { r.scenes.clear(); }},
  };
  EXPECT_EQ(error_of([] { DownstreamRequest{}.validate(); }), "");
  for (const auto& [field, spoil] : cases) {
    DownstreamRequest r;
    spoil(r);
    const auto message = error_of([&] { r.validate(); });
    EXPECT_NE(message.find(field), std::string::npos) << field << ": " << message;
  }
  EXPECT_NE(error_of([] { downstream_kind_from_string("nope"); }).find("'nope'"), std::string::npos);
  EXPECT_EQ(downstream_kind_from_string("motion"), DownstreamKind::kMotion);
  EXPECT_STREQ(downstream_kind_name(DownstreamKind::kGeometry), "geometry");
}

}  // namespace
}  // namespace segnav::sim::dataset
