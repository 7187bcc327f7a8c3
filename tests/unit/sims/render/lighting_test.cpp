// Scene lights in the renderer: a crafted floor with a box held above it under one point light.
// Every floor pixel the camera sees is classified analytically (does the segment from its hit
// point to the light cross the box?), and its rendered colour must be exactly the ambient term
// where the box blocks the light and the ambient plus the light's inverse-square term elsewhere.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <numbers>

#include "sims/render/camera.h"
#include "sims/render/lighting.h"
#include "sims/render/renderer.h"

namespace segnav::sim::render {
namespace {

constexpr float kAlbedo = 0.8f;

struct LitFloor {
  Scene scene;
  Eigen::Vector3f box_min{-0.5f, 0.95f, -0.5f}, box_max{0.5f, 1.05f, 0.5f};
  Light light;
  LitFloor() {
    scene.rooms.push_back({RoomKind::kLivingRoom, "living_room_1", {-5, -5}, {5, 5}});
    const int floor = scene.add_instance({"living_room_1/floor_0", category::kFloor, 0, {}});
    scene.instances[floor].material.color = Eigen::Vector3f::Ones();
    scene.add_quad(floor, {-5, 0, -5}, {-5, 0, 5}, {5, 0, 5}, {5, 0, -5}, Eigen::Vector3f::Constant(kAlbedo));
    const int table = scene.add_instance({"living_room_1/table_0", category::kTable, 0, {}});
    scene.add_box(table, (box_min + box_max) / 2, (box_max - box_min) / 2, 0.f, Eigen::Vector3f::Constant(0.5f));
    light.position = {1.0f, 2.5f, 0.2f};
    light.intensity = {2.0f, 1.5f, 1.0f};
    light.room = 0;
    scene.lights.push_back(light);
    scene.ambient = 0.15f;
  }
};

// Does the segment p -> q pass through the box grown by `grow` on every side?
bool segment_hits_box(const Eigen::Vector3f& p, const Eigen::Vector3f& q, Eigen::Vector3f lo, Eigen::Vector3f hi, float grow) {
  lo.array() -= grow;
  hi.array() += grow;
  float t0 = 0, t1 = 1;
  const Eigen::Vector3f d = q - p;
  for (int k = 0; k < 3; ++k) {
    if (std::abs(d[k]) < 1e-9f) {
      if (p[k] < lo[k] || p[k] > hi[k]) return false;
      continue;
    }
    float a = (lo[k] - p[k]) / d[k], b = (hi[k] - p[k]) / d[k];
    if (a > b) std::swap(a, b);
    t0 = std::max(t0, a);
    t1 = std::min(t1, b);
  }
  return t0 <= t1;
}

// The camera 4 m above the floor's centre looking straight down, square, 90° across.
CameraSpec square_spec(int size) { return {.width = size, .height = size, .hfov_deg = 90.f, .near_m = 0.01f, .far_m = 20.f}; }
CameraPose from_above() {
  CameraPose pose;
  pose.position = {0.0f, 4.0f, 0.0f};
  pose.pitch = -std::numbers::pi_v<float> / 2;
  return pose;
}

std::uint8_t expected_channel(float albedo, float irradiance) {
  return static_cast<std::uint8_t>(std::min(static_cast<float>(static_cast<int>(albedo * 255.f + 0.5f)) * irradiance, 255.f) + 0.5f);
}

TEST(Lighting, ShadowsFallExactlyWhereTheBoxBlocksTheLightAndLitFloorFollowsTheInverseSquare) {
  const LitFloor f;
  Renderer renderer(f.scene, {.threads = 1});
  ASSERT_TRUE(renderer.lit_by_scene());
  const CameraSpec spec = square_spec(96);
  const CameraPose pose = from_above();
  Frame frame;
  renderer.render(spec, pose, kOutputAll, frame);
  const CameraBasis basis(pose);
  int shadowed = 0, lit = 0;
  for (int y = 0; y < spec.height; ++y)
    for (int x = 0; x < spec.width; ++x) {
      const std::size_t i = static_cast<std::size_t>(y) * spec.width + x;
      if (frame.category[i] != category::kFloor) continue;
      const Eigen::Vector3f p = basis.origin + frame.depth[i] * pixel_ray(spec, basis, x, y);
      // Pixels within 2 cm of the shadow's edge could go either way: left out.
      const bool surely_blocked = segment_hits_box(p, f.light.position, f.box_min, f.box_max, -0.02f);
      const bool surely_open = !segment_hits_box(p, f.light.position, f.box_min, f.box_max, 0.02f);
      if (!surely_blocked && !surely_open) continue;
      const Eigen::Vector3f l = f.light.position - p;
      const float d2 = l.squaredNorm(), r = d2 / (detail::kLightRange * detail::kLightRange);
      const float window = (1 - r * r) * (1 - r * r);
      const float cosine = l.y() / std::sqrt(d2);
      for (int c = 0; c < 3; ++c) {
        const float irradiance = f.scene.ambient + (surely_open && d2 < detail::kLightRange * detail::kLightRange
                                                        ? f.light.intensity[c] * cosine * window / d2 : 0.f);
        EXPECT_NEAR(frame.rgb[3 * i + c], expected_channel(kAlbedo, irradiance), 1) << "pixel " << x << "," << y << " channel " << c
                                                                                   << (surely_blocked ? " (in shadow)" : " (lit)");
      }
      (surely_blocked ? shadowed : lit)++;
    }
  // The shadow is off-centre (the light is), so part of it shows beside the box.
  EXPECT_GT(shadowed, 100);
  EXPECT_GT(lit, 2000);
}

TEST(Lighting, ALitPixelIsBrighterThanAShadowedOne) {
  const LitFloor f;
  Renderer renderer(f.scene, {.threads = 1});
  const CameraSpec spec = square_spec(64);
  const CameraPose pose = from_above();
  Frame frame;
  renderer.render(spec, pose, kOutputAll, frame);
  const CameraBasis basis(pose);
  int darkest_lit = 255 * 3, brightest_shadow = 0;
  for (int y = 0; y < spec.height; ++y)
    for (int x = 0; x < spec.width; ++x) {
      const std::size_t i = static_cast<std::size_t>(y) * spec.width + x;
      if (frame.category[i] != category::kFloor) continue;
      const Eigen::Vector3f p = basis.origin + frame.depth[i] * pixel_ray(spec, basis, x, y);
      if ((f.light.position - p).norm() > 3.f) continue;  // far out the light fades into the ambient
      const int sum = frame.rgb[3 * i] + frame.rgb[3 * i + 1] + frame.rgb[3 * i + 2];
      if (segment_hits_box(p, f.light.position, f.box_min, f.box_max, -0.02f)) brightest_shadow = std::max(brightest_shadow, sum);
      else if (!segment_hits_box(p, f.light.position, f.box_min, f.box_max, 0.02f)) darkest_lit = std::min(darkest_lit, sum);
    }
  EXPECT_GT(darkest_lit, brightest_shadow);
}

TEST(Lighting, LightsOfAnotherRoomAndLightsSwitchedOffLeaveTheFixedShading) {
  LitFloor f;
  const CameraPose pose = from_above();
  const CameraSpec spec = square_spec(32);
  // A light that belongs to another room does not reach this room's floor: ambient only.
  f.scene.rooms.push_back({RoomKind::kKitchen, "kitchen_1", {5, -5}, {9, 5}});
  f.scene.lights[0].room = 1;
  Frame other;
  Renderer(f.scene, {.threads = 1}).render(spec, pose, kOutputRgb | kOutputCategory, other);
  for (std::size_t i = 0; i < other.category.size(); ++i)
    if (other.category[i] == category::kFloor) {
      ASSERT_EQ(other.rgb[3 * i], expected_channel(kAlbedo, f.scene.ambient)) << i;
    }
  // scene_lights off: the same image as the scene without lights.
  Frame off, none;
  Renderer(f.scene, {.threads = 1, .scene_lights = false}).render(spec, pose, kOutputRgb, off);
  f.scene.lights.clear();
  Renderer unlit(f.scene, {.threads = 1});
  EXPECT_FALSE(unlit.lit_by_scene());
  unlit.render(spec, pose, kOutputRgb, none);
  EXPECT_EQ(off.rgb, none.rgb);
}

}  // namespace
}  // namespace segnav::sim::render
