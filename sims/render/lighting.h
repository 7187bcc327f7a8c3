// Scene lights in the renderer: after a packet is shaded to its albedo (packet_shading.h), each
// lane's colour is multiplied by the irradiance at its hit: the ambient term plus every light of
// the hit's room within reach. The kShadowed strongest of them at each hit cast hard shadows
// (a weaker one only where it rivals the strongest, kShadowShare), one
// occlusion ray each, traced 16 lanes at a time with rtcOccluded16; the weaker ones (a far lamp of
// a long corridor, a second window) shine unshadowed, so the shading has no seams where the
// strongest change and a frame costs at most kShadowed shadow packets per primary packet.
//
// Falloff is inverse-square, windowed to zero at kLightRange as in Karis, "Real Shading in Unreal
// Engine 4" (2013): (1 - (d/R)^4)^2 / d^2, so that lights can be culled by distance without a seam.
#pragma once

#include <embree3/rtcore.h>

#include <cstdint>
#include <vector>

#include "sims/render/packet_shading.h"
#include "sims/scene/scene.h"

namespace segnav::sim::render::detail {

inline constexpr float kLightRange = 7.0f;  // metres
inline constexpr int kShadowed = 2;
// A light other than the strongest casts its shadow only where it gives at least this share of
// the strongest one's irradiance; elsewhere it shines unshadowed.
inline constexpr float kShadowShare = 0.3f;

struct LightTable {
  std::vector<Light> lights;
  std::vector<std::vector<int>> by_room;  // lights shining on room r at [r + 1]; [0]: no room
  std::vector<std::int32_t> room;         // per triangle (and the miss entry), -1: none
  float ambient = 0.2f;
  bool empty() const { return lights.empty(); }
  static LightTable build(const Scene& scene);
};

// Multiplies out.rgbx (albedo) by the lanes' irradiance. `packet` holds the traced primary rays.
void light_packet(const LightTable& lights, const ShadeTable& table, RTCScene scene,
                  const RTCRayHit16& packet, PacketShading& out);

}  // namespace segnav::sim::render::detail
