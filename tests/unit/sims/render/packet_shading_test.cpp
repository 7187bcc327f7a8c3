// The renderer's two packet-shading paths agree: the AVX-512 path (when the build has it) against
// the scalar reference, on random triangle tables and packets with hits, misses, every pattern and
// hit points on both sides of the pattern cells, and textured triangles (bilinear texels at the
// hit's barycentric coordinates, in the mip level the ray's footprint picks). The mip chain and
// the level choice on their own, and on a crafted checkerboard rendered from known heights.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <random>

#include "sims/render/packet_shading.h"
#include "sims/render/camera.h"
#include "sims/render/renderer.h"
#include "sims/scene/scene.h"

namespace segnav::sim::render::detail {
namespace {

ShadeTable random_table(std::mt19937& rng, int triangles) {
  std::uniform_int_distribution<std::uint32_t> byte(0, 255), pattern(0, 3);
  std::uniform_real_distribution<float> scale(0.05f, 2.f);
  ShadeTable t;
  for (int i = 0; i <= triangles; ++i) {  // the last entry is "nothing hit"
    t.color.push_back(byte(rng) | byte(rng) << 8 | byte(rng) << 16 | byte(rng) << 24);
    t.color2.push_back(byte(rng) | byte(rng) << 8 | byte(rng) << 16 | pattern(rng) << 24);
    t.instance.push_back(i == triangles ? -1 : static_cast<std::int32_t>(i / 3));
    t.inv_scale.push_back(i % 7 == 0 ? 0.f : 1.f / scale(rng));
  }
  t.normal.assign(3 * t.color.size(), 0.f);
  // A third of the triangles textured, with one of two small random textures.
  std::uniform_real_distribution<float> uv(-1.5f, 2.5f);
  for (int k = 0; k < 2; ++k) {
    ShadeTexture tex;
    tex.width = k == 0 ? 37 : 4;  // several levels, odd sizes folding
    tex.height = k == 0 ? 20 : 3;
    for (int p = 0; p < tex.width * tex.height; ++p) tex.texels.push_back(byte(rng) | byte(rng) << 8 | byte(rng) << 16);
    t.textures.push_back(tex);
  }
  t.texture.assign(t.color.size(), -1);
  t.uv.assign(6 * t.color.size(), 0.f);
  t.texel_density.assign(t.color.size(), 0.f);
  std::uniform_real_distribution<float> density(0.f, 400.f);
  std::normal_distribution<float> gauss(0.f, 1.f);
  for (int i = 0; i < triangles; ++i) {
    float n[3] = {gauss(rng), gauss(rng), gauss(rng)};
    const float len = std::sqrt(n[0] * n[0] + n[1] * n[1] + n[2] * n[2]);
    for (int k = 0; k < 3; ++k) t.normal[3 * static_cast<std::size_t>(i) + static_cast<std::size_t>(k)] = n[k] / len;
    if (i % 3 != 1) continue;
    t.texture[static_cast<std::size_t>(i)] = i % 2;
    t.color2[static_cast<std::size_t>(i)] |= kTexturedBit;
    t.texel_density[static_cast<std::size_t>(i)] = density(rng);
    for (int k = 0; k < 6; ++k) t.uv[6 * static_cast<std::size_t>(i) + static_cast<std::size_t>(k)] = uv(rng);
  }
  build_mips(t);
  return t;
}

int channel_difference(std::uint32_t a, std::uint32_t b) {
  int worst = 0;
  for (int c = 0; c < 4; ++c) {
    const int x = static_cast<int>((a >> (8 * c)) & 255u), y = static_cast<int>((b >> (8 * c)) & 255u);
    worst = std::max(worst, std::abs(x - y));
  }
  return worst;
}

TEST(PacketShading, VectorisedPathMatchesTheScalarReference) {
  if (!kShadePacketVectorised) GTEST_SKIP() << "this build has only the scalar path (no AVX-512)";
  std::mt19937 rng(7);
  const int triangles = 500;
  const ShadeTable table = random_table(rng, triangles);
  std::uniform_int_distribution<std::uint32_t> prim(0, triangles - 1);
  std::uniform_real_distribution<float> unit(-1.f, 1.f), depth(0.01f, 10.f);
  std::bernoulli_distribution miss(0.15);
  int lanes = 0, exact_rgb = 0, patterned = 0, textured = 0;
  for (int p = 0; p < 2000; ++p) {
    alignas(64) RTCRayHit16 packet{};
    for (int l = 0; l < 16; ++l) {
      packet.hit.geomID[l] = miss(rng) ? RTC_INVALID_GEOMETRY_ID : 0u;
      // Every fifth packet sees one textured triangle in all its lanes (a wall or a floor).
      packet.hit.primID[l] = p % 5 == 0 ? static_cast<std::uint32_t>(3 * (p % 150) + 1) : prim(rng);
      packet.ray.tfar[l] = depth(rng);
      packet.hit.u[l] = 0.5f * (unit(rng) + 1.f);
      packet.hit.v[l] = (1.f - packet.hit.u[l]) * 0.5f * (unit(rng) + 1.f);
      packet.ray.dir_x[l] = unit(rng);
      packet.ray.dir_y[l] = unit(rng);
      packet.ray.dir_z[l] = unit(rng);
    }
    ShadeArgs args;
    args.miss = static_cast<std::uint32_t>(triangles);
    args.ox = 3.f * unit(rng), args.oy = 1.5f + unit(rng), args.oz = 3.f * unit(rng);
    args.want_instance = args.want_rgb = true;
    args.pixel_angle = p % 4 == 0 ? 0.f : 0.002f * static_cast<float>(p % 13);  // level 0 and up
    alignas(64) PacketShading vectorised, reference;
    shade_packet(table, packet, args, vectorised);
    shade_packet_reference(table, packet, args, reference);
    for (int l = 0; l < 16; ++l, ++lanes) {
      ASSERT_EQ(vectorised.prim[l], reference.prim[l]) << "packet " << p << " lane " << l;
      ASSERT_EQ(vectorised.t[l], reference.t[l]);
      ASSERT_EQ(vectorised.color[l], reference.color[l]);
      ASSERT_EQ(vectorised.instance[l], reference.instance[l]);
      // A fused multiply-add may round a channel the other way at an exact .0 boundary.
      ASSERT_LE(channel_difference(vectorised.rgbx[l], reference.rgbx[l]), 1)
          << std::hex << vectorised.rgbx[l] << " vs " << reference.rgbx[l];
      exact_rgb += vectorised.rgbx[l] == reference.rgbx[l];
      patterned += ((table.color2[reference.prim[l]] >> 24) & 0x7Fu) != 0 && reference.rgbx[l] != (table.color[reference.prim[l]] & 0xFFFFFFu);
      textured += (table.color2[reference.prim[l]] & kTexturedBit) != 0;
    }
  }
  EXPECT_GT(exact_rgb, lanes * 99 / 100);
  EXPECT_GT(patterned, lanes / 4) << "the packets exercise the pattern shading";
  EXPECT_GT(textured, lanes / 5) << "the packets exercise the texture sampling";
}

TEST(TextureMips, TheChainHalvesDownToOneTexelAndAveragesEachTwoByTwo) {
  ShadeTable t;
  ShadeTexture checker;  // 8 x 4, one-texel black and white checks
  checker.width = 8;
  checker.height = 4;
  for (int y = 0; y < 4; ++y)
    for (int x = 0; x < 8; ++x) checker.texels.push_back((x + y) % 2 ? 0xFFFFFFu : 0u);
  ShadeTexture odd;  // 5 x 1: the last of each pair folds the odd texel in
  odd.width = 5;
  odd.height = 1;
  odd.texels = {0, 30, 60, 90, 120};
  t.textures = {checker, odd};
  build_mips(t);
  ASSERT_EQ(t.mips.levels, (std::vector<std::int32_t>{4, 3}));
  const auto level = [&](int texture, int l) {
    const auto e = static_cast<std::size_t>(texture * kMaxMipLevels + l);
    return std::vector<std::uint32_t>(t.mips.pool.begin() + t.mips.offset[e],
                                      t.mips.pool.begin() + t.mips.offset[e] + t.mips.width[e] * t.mips.height[e]);
  };
  EXPECT_EQ(t.mips.width[1], 4);
  EXPECT_EQ(t.mips.height[1], 2);
  EXPECT_EQ(level(0, 0), checker.texels);
  for (auto p : level(0, 1)) EXPECT_EQ(p, 0x808080u) << "each 2x2 of a checker is half white (rounded)";
  EXPECT_EQ(level(0, 3).size(), 1u);
  EXPECT_EQ(level(1, 1), (std::vector<std::uint32_t>{15, 90}));  // (0 + 30) / 2, (60 + 90 + 120) / 3
  EXPECT_EQ(level(1, 2), (std::vector<std::uint32_t>{53}));       // (15 + 90) / 2, rounded
}

TEST(TextureMips, TheLevelIsTheRoundedLogOfTexelsPerPixel) {
  EXPECT_EQ(mip_level(0.f, 8), 0);
  EXPECT_EQ(mip_level(1.4f, 8), 0);
  EXPECT_EQ(mip_level(1.42f, 8), 1);
  EXPECT_EQ(mip_level(2.f, 8), 1);
  EXPECT_EQ(mip_level(8.f, 8), 3);
  EXPECT_EQ(mip_level(11.2f, 8), 3);
  EXPECT_EQ(mip_level(11.4f, 8), 4);
  EXPECT_EQ(mip_level(1e6f, 8), 7) << "clamped to the last level";
  const float p0[3] = {0, 0, 0}, p1[3] = {2, 0, 0}, p2[3] = {0, 0, 2};
  const float uv[6] = {0, 0, 1, 0, 0, 1};
  EXPECT_FLOAT_EQ(texel_density(p0, p1, p2, uv, 256, 256), 128.f) << "256 texels over 2 m";
}

// A floor of one-texel black and white checks, 64 texels per metre, seen straight down from a
// height h: the centre pixel's footprint is pixel_angle * h * 64 texels, which picks the level.
// Close by the pixel is one check (black or white); from far, a level where every texel is the
// checks' mean grey.
TEST(TextureMips, ACheckerboardFloorTurnsGreyAtTheDistanceItsLevelSays) {
  Scene scene;
  Instance floor_instance;
  floor_instance.name = "floor";
  floor_instance.category = category::kFloor;
  floor_instance.material.color = {1, 1, 1};
  const int floor = scene.add_instance(floor_instance);
  scene.add_quad(floor, {-4, 0, 4}, {4, 0, 4}, {4, 0, -4}, {-4, 0, -4}, {1, 1, 1});
  Texture tex;
  tex.source = "checker";
  tex.width = tex.height = 512;
  tex.rgb.resize(3 * 512 * 512);
  for (int y = 0; y < 512; ++y)
    for (int x = 0; x < 512; ++x)
      for (int c = 0; c < 3; ++c) tex.rgb[3 * (static_cast<std::size_t>(y) * 512 + x) + c] = (x + y) % 2 ? 255 : 0;
  scene.textures = {tex};
  scene.triangle_texture.assign(scene.triangle_count(), 0);
  for (const auto& p : scene.positions) scene.uvs.emplace_back((p.x() + 4.f) / 8.f, (p.z() + 4.f) / 8.f);
  RendererConfig config;
  config.ambient = 1.f;  // unshaded: the texel itself
  Renderer renderer(scene, config);
  CameraSpec spec;
  spec.width = spec.height = 64;
  const float pixel_angle = 2.f * ImagePlane(spec).tan_x / 64.f;
  // The darkest and brightest of the centre 8 x 8 pixels.
  const auto centre = [&](float height) {
    CameraPose pose;
    pose.position = {0.0031f, height, 0.0017f};
    pose.pitch = -static_cast<float>(M_PI) / 2.f;
    Frame frame;
    renderer.render(spec, pose, kOutputRgb, frame);
    int lo = 255, hi = 0;
    for (int y = 28; y < 36; ++y)
      for (int x = 28; x < 36; ++x) {
        const int v = frame.rgb[3 * (static_cast<std::size_t>(y) * 64 + static_cast<std::size_t>(x))];
        lo = std::min(lo, v);
        hi = std::max(hi, v);
      }
    return std::pair{lo, hi};
  };
  // Level 0 below a footprint of 1.41 texels, level 2 from 2.83 to 5.66.
  const float level0_height = 1.2f / (pixel_angle * 64.f), level2_height = 4.5f / (pixel_angle * 64.f);
  EXPECT_EQ(mip_level(pixel_angle * level0_height * 64.f, 10), 0);
  EXPECT_EQ(mip_level(pixel_angle * level2_height * 64.f, 10), 2);
  const auto [near_lo, near_hi] = centre(level0_height);
  const auto [far_lo, far_hi] = centre(level2_height);
  EXPECT_LT(near_lo, 70) << "level 0: dark checks";
  EXPECT_GT(near_hi, 185) << "level 0: bright checks";
  EXPECT_GE(far_lo, 126) << "level 2: the checks' mean grey";
  EXPECT_LE(far_hi, 130) << "level 2: the checks' mean grey";
}

TEST(PacketShading, MissesResolveToTheLastEntry) {
  std::mt19937 rng(3);
  const ShadeTable table = random_table(rng, 10);
  alignas(64) RTCRayHit16 packet{};
  for (int l = 0; l < 16; ++l) {
    packet.hit.geomID[l] = RTC_INVALID_GEOMETRY_ID;
    packet.ray.tfar[l] = 5.f;
  }
  ShadeArgs args;
  args.miss = 10;
  args.want_instance = true;
  for (auto shade : {&shade_packet, &shade_packet_reference}) {
    alignas(64) PacketShading out;
    shade(table, packet, args, out);
    for (int l = 0; l < 16; ++l) {
      EXPECT_EQ(out.prim[l], 10u);
      EXPECT_EQ(out.t[l], 0.f);
      EXPECT_EQ(out.instance[l], -1);
      EXPECT_EQ(out.color[l], table.color[10]);
    }
  }
}

}  // namespace
}  // namespace segnav::sim::render::detail
