#include "sims/scene/subdivide.h"

#include <unordered_map>

#include "sims/core/check.h"

namespace segnav::sim {
namespace {

Scene subdivided_once(const Scene& in) {
  Scene out = in;
  out.triangles.clear();
  out.triangle_instance.clear();
  out.triangle_texture.clear();
  const bool uvs = !in.uvs.empty(), textures = !in.triangle_texture.empty();
  SEGNAV_CHECK(in.triangles.size() * 4 < (1ull << 31) && in.positions.size() + in.triangles.size() * 3 / 2 < (1ull << 31),
               "subdividing " + std::to_string(in.triangles.size()) + " triangles once more passes 2^31");
  out.triangles.reserve(in.triangles.size() * 4);
  out.triangle_instance.reserve(in.triangles.size() * 4);
  if (textures) out.triangle_texture.reserve(in.triangles.size() * 4);
  std::unordered_map<std::uint64_t, std::uint32_t> midpoints;
  midpoints.reserve(in.triangles.size() * 2);
  const auto midpoint = [&](std::uint32_t a, std::uint32_t b) {
    const std::uint64_t key = a < b ? (std::uint64_t{a} << 32 | b) : (std::uint64_t{b} << 32 | a);
    const auto [it, added] = midpoints.try_emplace(key, static_cast<std::uint32_t>(out.positions.size()));
    if (added) {
      out.positions.push_back(0.5f * (in.positions[a] + in.positions[b]));
      out.colors.push_back(0.5f * (in.colors[a] + in.colors[b]));
      if (uvs) out.uvs.push_back(0.5f * (in.uvs[a] + in.uvs[b]));
    }
    return it->second;
  };
  for (std::size_t t = 0; t < in.triangles.size(); ++t) {
    const auto& [a, b, c] = in.triangles[t];
    const std::uint32_t ab = midpoint(a, b), bc = midpoint(b, c), ca = midpoint(c, a);
    // The same winding as the parent: counter-clockwise stays the front.
    for (const std::array<std::uint32_t, 3>& child : {std::array{a, ab, ca}, std::array{ab, b, bc}, std::array{ca, bc, c},
                                                      std::array{ab, bc, ca}}) {
      out.triangles.push_back(child);
      out.triangle_instance.push_back(in.triangle_instance[t]);
      if (textures) out.triangle_texture.push_back(in.triangle_texture[t]);
    }
  }
  return out;
}

}  // namespace

Scene subdivided(const Scene& scene, int times) {
  SEGNAV_CHECK(times >= 0 && times <= 8, "--subdivide must be in 0..8, not " + std::to_string(times));
  Scene out = scene;
  for (int i = 0; i < times; ++i) out = subdivided_once(out);
  if (times > 0) out.name = scene.name + "_x" + std::to_string(1 << (2 * times));
  return out;
}

}  // namespace segnav::sim
