// Packet shading, the renderer's inner loop: what the 16 lanes of one traced Embree packet resolve
// to (triangle, depth, packed colour and category, instance, pattern-shaded RGB). Two paths: the
// scalar reference and, when the build targets AVX-512, all 16 lanes at once with gathers; the
// renderer uses the fastest built, and tests/unit/sims/packet_shading_test.cpp holds the two equal.
#pragma once

#include <embree3/rtcore.h>

#include <cstdint>
#include <vector>

namespace segnav::sim::render::detail {

// Everything the shader needs per triangle, as parallel arrays so that the 16 lanes of a packet
// gather each field with one vector load. The light is fixed and every triangle flat, so Lambert
// shading is folded into the colours here, once. The last entry stands for "nothing hit".
// A textured triangle (kTexturedBit in its color2) multiplies its colour by the texel at the hit,
// bilinear in its texture; both shading paths sample through one scalar function, per lane.
struct ShadeTexture {
  int width = 0, height = 0;
  std::vector<std::uint32_t> texels;  // r | g << 8 | b << 16, top row first
};

inline constexpr std::uint32_t kTexturedBit = 0x80u << 24;

struct ShadeTable {
  std::vector<std::uint32_t> color;   // r | g << 8 | b << 16 | category << 24
  std::vector<std::uint32_t> color2;  // second pattern colour, (pattern | textured 0x80) << 24
  std::vector<std::int32_t> instance;
  std::vector<float> inv_scale;       // 1 / pattern period
  std::vector<float> normal;          // 3 per triangle, unit, winding direction
  std::vector<std::int32_t> texture;  // per triangle, index into textures (-1: none); empty if none
  std::vector<float> uv;              // 6 per triangle (u, v of its corners); empty if no textures
  std::vector<ShadeTexture> textures;
};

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
};

void shade_packet_reference(const ShadeTable& table, const RTCRayHit16& packet, const ShadeArgs& args, PacketShading& out);
void shade_packet(const ShadeTable& table, const RTCRayHit16& packet, const ShadeArgs& args, PacketShading& out);

#if defined(__AVX512F__)
inline constexpr bool kShadePacketVectorised = true;
#else
inline constexpr bool kShadePacketVectorised = false;  // shade_packet is the reference
#endif

}  // namespace segnav::sim::render::detail
