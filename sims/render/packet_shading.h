// Packet shading, the renderer's inner loop: what the 16 lanes of one traced Embree packet resolve
// to (triangle, depth, packed colour and category, instance, pattern-shaded RGB). Two paths: the
// scalar reference and, when the build targets AVX-512, all 16 lanes at once with gathers; the
// renderer uses the fastest built, and tests/unit/sims/render/packet_shading_test.cpp holds the two equal.
#pragma once

#include <embree3/rtcore.h>

#include <cstdint>
#include <vector>

namespace segnav::sim::render::detail {

// Everything the shader needs per triangle, as parallel arrays so that the 16 lanes of a packet
// gather each field with one vector load. The light is fixed and every triangle flat, so Lambert
// shading is folded into the colours here, once. The last entry stands for "nothing hit".
// A textured triangle (kTexturedBit in its color2) multiplies its colour by the texel at the hit:
// bilinear in the mip level its ray footprint picks (texture_mip.h). The vector path gathers
// every textured lane's texels at once from one pool of every level of every texture.
struct ShadeTexture {
  int width = 0, height = 0;
  std::vector<std::uint32_t> texels;  // r | g << 8 | b << 16, top row first
};

inline constexpr std::uint32_t kTexturedBit = 0x80u << 24;
inline constexpr int kMaxMipLevels = 16;

// Every texture's mip chain (level 0 the texture itself, each next one a 2x2 box filter of the
// last, down to 1x1) in one pool; level L of texture k is entry k * kMaxMipLevels + L.
struct ShadeMips {
  std::vector<std::uint32_t> pool;
  std::vector<std::int32_t> offset, width, height;  // per entry; unused entries 0
  std::vector<std::int32_t> levels;                 // per texture
};

struct ShadeTable {
  std::vector<std::uint32_t> color;   // r | g << 8 | b << 16 | category << 24
  std::vector<std::uint32_t> color2;  // second pattern colour, (pattern | textured 0x80) << 24
  std::vector<std::int32_t> instance;
  std::vector<float> inv_scale;       // 1 / pattern period
  std::vector<float> normal;          // 3 per triangle, unit, winding direction
  std::vector<std::int32_t> texture;  // per triangle, index into textures (-1: none); empty if none
  std::vector<float> uv;              // 6 per triangle (u, v of its corners); empty if no textures
  std::vector<float> texel_density;   // per triangle: level-0 texels per metre of its surface (0: level 0 always)
  std::vector<ShadeTexture> textures;  // level 0 of each; build_mips() makes `mips` from them
  ShadeMips mips;
};

// Fills table.mips from table.textures.
void build_mips(ShadeTable& table);

// The level whose texels are closest to one per pixel: round(log2(texels per pixel)) clamped to
// [0, levels - 1], by comparisons against 2^(k - 1/2) so that both paths agree bit for bit.
int mip_level(float texels_per_pixel, int levels);

// Texels of level 0 per metre of a triangle: sqrt(area in texels / area in m^2).
float texel_density(const float p0[3], const float p1[3], const float p2[3], const float uv[6], int width, int height);

// What the 16 lanes of one packet resolve to, before it is written into the frame.
struct alignas(64) PacketShading {
  std::uint32_t prim[16];      // triangle, or the miss entry
  float t[16];                 // depth; 0 on a miss
  std::uint32_t color[16];     // packed colour with the category in the top byte
  std::int32_t instance[16];
  std::uint32_t rgbx[16];      // shaded colour, r | g << 8 | b << 16
};

struct ShadeArgs {
  std::uint32_t miss = 0;         // the table entry standing for "nothing hit" (the last one)
  float ox = 0, oy = 0, oz = 0;   // ray origin, shared by the packet's lanes
  bool want_instance = false, want_rgb = false;
  // Radians across one pixel at the image centre (2 tan(hfov/2) / width): with the hit's
  // distance and incidence, the ray's footprint that picks the mip level. 0: level 0.
  float pixel_angle = 0;
};

void shade_packet_reference(const ShadeTable& table, const RTCRayHit16& packet, const ShadeArgs& args, PacketShading& out);
void shade_packet(const ShadeTable& table, const RTCRayHit16& packet, const ShadeArgs& args, PacketShading& out);

#if defined(__AVX512F__)
inline constexpr bool kShadePacketVectorised = true;
#else
inline constexpr bool kShadePacketVectorised = false;  // shade_packet is the reference
#endif

}  // namespace segnav::sim::render::detail
