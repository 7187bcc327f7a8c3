#include "sims/render/lighting.h"

#include <algorithm>
#include <cmath>
#include <limits>

namespace segnav::sim::render::detail {

LightTable LightTable::build(const Scene& scene) {
  LightTable t;
  t.lights = scene.lights;
  t.ambient = scene.ambient;
  t.by_room.assign(scene.rooms.size() + 1, {});
  for (int i = 0; i < static_cast<int>(t.lights.size()); ++i) {
    const int room = t.lights[static_cast<std::size_t>(i)].room;
    if (room >= 0) {
      t.by_room[static_cast<std::size_t>(room) + 1].push_back(i);
    } else {  // a light of no room shines everywhere
      for (auto& list : t.by_room) list.push_back(i);
    }
  }
  t.room.resize(scene.triangles.size() + 1, -1);
  for (std::size_t i = 0; i < scene.triangles.size(); ++i)
    t.room[i] = scene.instances[static_cast<std::size_t>(scene.triangle_instance[i])].room;
  return t;
}

void light_packet(const LightTable& lights, const ShadeTable& table, RTCScene scene,
                  const RTCRayHit16& packet, PacketShading& out) {
  constexpr float kOffset = 1e-3f;  // shadow rays start this far off the surface
  constexpr float kRange2 = kLightRange * kLightRange;
  alignas(64) float px[16], py[16], pz[16], nx[16], ny[16], nz[16];
  float irradiance[16][3];
  bool lit[16];
  // Each lane's kShadowed strongest lights, by unshadowed irradiance.
  const Light* strongest[16][kShadowed];
  float weight[16][kShadowed];
  for (int l = 0; l < 16; ++l) {
    lit[l] = packet.hit.geomID[l] != RTC_INVALID_GEOMETRY_ID;
    for (int k = 0; k < kShadowed; ++k) strongest[l][k] = nullptr, weight[l][k] = 0.f;
    if (!lit[l]) continue;
    const float t = out.t[l];
    px[l] = packet.ray.org_x[l] + t * packet.ray.dir_x[l];
    py[l] = packet.ray.org_y[l] + t * packet.ray.dir_y[l];
    pz[l] = packet.ray.org_z[l] + t * packet.ray.dir_z[l];
    const float* n = &table.normal[3 * static_cast<std::size_t>(out.prim[l])];
    // Two-sided: the normal that faces the camera.
    const float facing = n[0] * packet.ray.dir_x[l] + n[1] * packet.ray.dir_y[l] + n[2] * packet.ray.dir_z[l] > 0 ? -1.f : 1.f;
    nx[l] = facing * n[0], ny[l] = facing * n[1], nz[l] = facing * n[2];
    for (auto& c : irradiance[l]) c = lights.ambient;
    for (const int index : lights.by_room[static_cast<std::size_t>(lights.room[out.prim[l]] + 1)]) {
      const Light& light = lights.lights[static_cast<std::size_t>(index)];
      const float lx = light.position.x() - px[l], ly = light.position.y() - py[l], lz = light.position.z() - pz[l];
      const float d2 = lx * lx + ly * ly + lz * lz;
      if (d2 >= kRange2 || d2 < 1e-8f) continue;
      const float inv_d = 1.f / std::sqrt(d2);
      const float cos_surface = (lx * nx[l] + ly * ny[l] + lz * nz[l]) * inv_d;
      if (cos_surface <= 0) continue;
      float lobe = 1.f;
      if (light.kind == Light::Kind::kWindow) {
        lobe = -(lx * light.direction.x() + ly * light.direction.y() + lz * light.direction.z()) * inv_d;
        if (lobe <= 0) continue;
      }
      const float x = d2 / kRange2, window = (1.f - x * x) * (1.f - x * x);
      float w = cos_surface * lobe * window / d2;
      const Light* candidate = &light;
      // Keep the strongest in the shadowed slots; what drops out shines unshadowed.
      for (int k = 0; k < kShadowed; ++k)
        if (w > weight[l][k]) std::swap(w, weight[l][k]), std::swap(candidate, strongest[l][k]);
      if (candidate)
        for (int c = 0; c < 3; ++c) irradiance[l][c] += w * candidate->intensity[c];
    }
  }
  RTCIntersectContext context;
  rtcInitIntersectContext(&context);
  // Neighbouring pixels' rays towards the same light start close and converge: coherent.
  context.flags = RTC_INTERSECT_CONTEXT_FLAG_COHERENT;
  alignas(64) RTCRay16 shadow;
  alignas(64) int valid[16];
  for (int slot = 0; slot < kShadowed; ++slot) {
    bool any = false;
    for (int l = 0; l < 16; ++l) {
      valid[l] = 0;
      const Light* light = strongest[l][slot];
      if (!light) continue;
      // A light far weaker than the strongest casts no shadow worth its ray.
      if (slot > 0 && weight[l][slot] < kShadowShare * weight[l][0]) {
        for (int c = 0; c < 3; ++c) irradiance[l][c] += weight[l][slot] * light->intensity[c];
        continue;
      }
      const float ox = px[l] + kOffset * nx[l], oy = py[l] + kOffset * ny[l], oz = pz[l] + kOffset * nz[l];
      shadow.org_x[l] = ox, shadow.org_y[l] = oy, shadow.org_z[l] = oz;
      shadow.dir_x[l] = light->position.x() - ox, shadow.dir_y[l] = light->position.y() - oy, shadow.dir_z[l] = light->position.z() - oz;
      shadow.tnear[l] = 0.f;
      shadow.tfar[l] = 1.f - 1e-4f;  // up to the light, not past it (the direction spans the gap)
      shadow.time[l] = 0.f;
      shadow.mask[l] = 0xFFFFFFFFu;
      shadow.id[l] = 0;
      shadow.flags[l] = 0;
      valid[l] = -1;
      any = true;
    }
    if (!any) continue;
    rtcOccluded16(valid, scene, &context, &shadow);
    for (int l = 0; l < 16; ++l) {
      if (!valid[l] || shadow.tfar[l] == -std::numeric_limits<float>::infinity()) continue;
      for (int c = 0; c < 3; ++c) irradiance[l][c] += weight[l][slot] * strongest[l][slot]->intensity[c];
    }
  }
  for (int l = 0; l < 16; ++l) {
    if (!lit[l]) continue;
    std::uint32_t rgb = 0;
    for (int c = 0; c < 3; ++c) {
      const float v = static_cast<float>((out.rgbx[l] >> (8 * c)) & 255u) * irradiance[l][c];
      rgb |= static_cast<std::uint32_t>(std::min(v, 255.f) + 0.5f) << (8 * c);
    }
    out.rgbx[l] = rgb;
  }
}

}  // namespace segnav::sim::render::detail
