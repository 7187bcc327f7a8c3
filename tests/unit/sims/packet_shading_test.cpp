// The renderer's two packet-shading paths agree: the AVX-512 path (when the build has it) against
// the scalar reference, on random triangle tables and packets with hits, misses, every pattern and
// hit points on both sides of the pattern cells, and textured triangles (bilinear texels at the
// hit's barycentric coordinates).
#include <gtest/gtest.h>

#include <algorithm>
#include <cstdint>
#include <cstdlib>
#include <random>

#include "sims/render/packet_shading.h"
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
    tex.width = 3 + k;
    tex.height = 5 - k;
    for (int p = 0; p < tex.width * tex.height; ++p) tex.texels.push_back(byte(rng) | byte(rng) << 8 | byte(rng) << 16);
    t.textures.push_back(tex);
  }
  t.texture.assign(t.color.size(), -1);
  t.uv.assign(6 * t.color.size(), 0.f);
  for (int i = 0; i < triangles; ++i) {
    if (i % 3 != 1) continue;
    t.texture[static_cast<std::size_t>(i)] = i % 2;
    t.color2[static_cast<std::size_t>(i)] |= kTexturedBit;
    for (int k = 0; k < 6; ++k) t.uv[6 * static_cast<std::size_t>(i) + static_cast<std::size_t>(k)] = uv(rng);
  }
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
      packet.hit.primID[l] = prim(rng);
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
