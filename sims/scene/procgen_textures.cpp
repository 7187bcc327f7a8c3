// Procedural textures for generated scenes: wood planks, tiles, fabric weave, carpet, wallpaper
// and plaster, drawn from the scene's seed, and the texture coordinates that put them on every
// surface (Scene::textures, uvs, triangle_texture; the renderer samples them like a loaded scene's).
//
// Each texture is a luminance pattern with a faint tint; the instance's material colour gives the
// hue. Colours come from one palette shared by every category and textures from one set shared
// by all furniture, so that neither colour nor texture gives a category away. Floors, walls and
// ceilings take the textures their kind of room has in homes (tiles in bathrooms, kitchens and
// laundries; carpet or wood in bedrooms; wallpaper or plaster on walls).
//
// Determinism: integer hashes and polynomial smoothing only, plus sqrt (correctly rounded in
// IEEE 754); no libm transcendental enters, so a seed gives the same texels everywhere.
#include <Eigen/Geometry>

#include "sims/scene/procgen_parts.h"

namespace segnav::sim::procgen {

namespace {

constexpr int kTextureSize = 128;  // texels a side; one repeat covers kRepeat metres (below)

std::uint32_t hash2(std::uint32_t seed, int x, int y) {
  std::uint32_t h = seed ^ (static_cast<std::uint32_t>(x) * 0x8da6b343u) ^ (static_cast<std::uint32_t>(y) * 0xd8163841u);
  h ^= h >> 15;
  h *= 0x2c1b3c6du;
  h ^= h >> 12;
  h *= 0x297a2d39u;
  return h ^ (h >> 15);
}
float unit(std::uint32_t h) { return static_cast<float>(h >> 8) * 0x1.0p-24f; }

// Value noise on a lattice of `period` cells per texture side, tiling with the texture.
float noise(std::uint32_t seed, float x, float y, int period) {
  const float fx = x * static_cast<float>(period), fy = y * static_cast<float>(period);
  const int ix = static_cast<int>(std::floor(fx)), iy = static_cast<int>(std::floor(fy));
  const float tx = fx - static_cast<float>(ix), ty = fy - static_cast<float>(iy);
  const float sx = tx * tx * (3 - 2 * tx), sy = ty * ty * (3 - 2 * ty);
  auto at = [&](int i, int j) { return unit(hash2(seed, ((i % period) + period) % period, ((j % period) + period) % period)); };
  const float a = at(ix, iy), b = at(ix + 1, iy), c = at(ix, iy + 1), d = at(ix + 1, iy + 1);
  return a + (b - a) * sx + (c - a) * sy + (a - b - c + d) * sx * sy;
}
float fbm(std::uint32_t seed, float x, float y, int period, int octaves) {
  float sum = 0, amp = 0.5f, norm = 0;
  for (int o = 0; o < octaves; ++o) {
    sum += amp * noise(seed + static_cast<std::uint32_t>(o) * 977u, x, y, period << o);
    norm += amp;
    amp *= 0.5f;
  }
  return sum / norm;
}
float fract(float v) { return v - std::floor(v); }

enum class Kind { kWood, kTiles, kFabric, kCarpet, kWallpaper, kPlaster };
constexpr int kKinds = 6;
constexpr float kRepeat[kKinds] = {1.2f, 0.9f, 0.4f, 0.8f, 0.7f, 1.5f};  // metres per repeat

// One texture of `kind`: luminance in about [0.45, 1], times a tint.
Texture make_texture(Kind kind, std::uint32_t seed, int variant) {
  Rng rng(seed);
  Texture t;
  t.width = t.height = kTextureSize;
  t.rgb.resize(3 * kTextureSize * kTextureSize);
  t.source = "procedural:" + std::to_string(static_cast<int>(kind)) + ":" + std::to_string(variant);
  const Vector3f tint = Vector3f::Ones() - Vector3f(rng.uniform(0, 0.12f), rng.uniform(0, 0.12f), rng.uniform(0, 0.12f));
  const int planks = rng.range(3, 6), tiles = rng.range(2, 6), threads = 16 * rng.range(1, 3);
  const float rings = rng.uniform(6.f, 14.f), stripes = static_cast<float>(rng.range(4, 10));
  const bool diamonds = rng.chance(0.5f);
  for (int y = 0; y < kTextureSize; ++y)
    for (int x = 0; x < kTextureSize; ++x) {
      const float u = (static_cast<float>(x) + 0.5f) / kTextureSize, v = (static_cast<float>(y) + 0.5f) / kTextureSize;
      float lum = 1.0f;
      switch (kind) {
        case Kind::kWood: {
          const int plank = static_cast<int>(v * static_cast<float>(planks));
          const float offset = unit(hash2(seed, plank, 7));
          const float grain = fract((u + offset) * rings + 3.0f * fbm(seed + static_cast<std::uint32_t>(plank), u, v, 4, 3));
          const float seam = fract(v * static_cast<float>(planks)) < 0.04f ? 0.55f : 1.0f;
          lum = seam * (0.62f + 0.18f * unit(hash2(seed, plank, 3)) + 0.2f * grain * grain);
          break;
        }
        case Kind::kTiles: {
          const float gu = fract(u * static_cast<float>(tiles)), gv = fract(v * static_cast<float>(tiles));
          const bool grout = gu < 0.05f || gv < 0.05f;
          const int tu = static_cast<int>(u * static_cast<float>(tiles)), tv = static_cast<int>(v * static_cast<float>(tiles));
          lum = grout ? 0.5f : 0.8f + 0.15f * unit(hash2(seed, tu, tv)) + 0.05f * fbm(seed, u, v, 16, 2);
          break;
        }
        case Kind::kFabric: {
          const int tx = static_cast<int>(u * static_cast<float>(threads)), ty = static_cast<int>(v * static_cast<float>(threads));
          const bool over = ((tx + ty) & 1) != 0;
          const float along = over ? fract(u * static_cast<float>(threads)) : fract(v * static_cast<float>(threads));
          lum = 0.72f + 0.2f * (1.0f - 4.0f * (along - 0.5f) * (along - 0.5f)) + 0.08f * unit(hash2(seed, x, y));
          break;
        }
        case Kind::kCarpet:
          lum = 0.62f + 0.25f * fbm(seed, u, v, 8, 4) + 0.13f * unit(hash2(seed, x, y));
          break;
        case Kind::kWallpaper: {
          const float s = diamonds ? fract(u * stripes + v * stripes) * fract(u * stripes - v * stripes + 0.5f)
                                   : fract(u * stripes);
          lum = (diamonds ? s > 0.12f : s > 0.5f) ? 0.95f : 0.78f;
          lum -= 0.05f * fbm(seed, u, v, 8, 2);
          break;
        }
        case Kind::kPlaster:
          lum = 0.86f + 0.14f * fbm(seed, u, v, 4, 4);
          break;
      }
      for (int c = 0; c < 3; ++c) {
        const float value = std::clamp(lum * tint[c], 0.0f, 1.0f);
        t.rgb[3 * (static_cast<std::size_t>(y) * kTextureSize + static_cast<std::size_t>(x)) + static_cast<std::size_t>(c)] =
            static_cast<std::uint8_t>(value * 255.0f + 0.5f);
      }
    }
  return t;
}

// The colours every category draws from: woods, neutrals, fabrics of many hues.
Vector3f palette_colour(Rng& rng) {
  switch (rng.range(0, 3)) {
    case 0: return hsv(rng.uniform(0.05f, 0.11f), rng.uniform(0.35f, 0.7f), rng.uniform(0.35f, 0.85f));  // wood
    case 1: return hsv(rng.uniform(), rng.uniform(0.0f, 0.12f), rng.uniform(0.45f, 0.95f));             // neutral
    default: return hsv(rng.uniform(), rng.uniform(0.2f, 0.75f), rng.uniform(0.3f, 0.9f));             // fabric, paint
  }
}

bool is_structure(CategoryId c) {
  return c == category::kFloor || c == category::kWall || c == category::kCeiling;
}

}  // namespace

void texture_scene(Scene& scene, std::uint64_t seed) {
  Rng rng(seed ^ 0x7e97e5ULL);
  constexpr int kVariants = 2;
  const auto first = static_cast<std::int32_t>(scene.textures.size());
  for (int k = 0; k < kKinds; ++k)
    for (int v = 0; v < kVariants; ++v)
      scene.textures.push_back(make_texture(static_cast<Kind>(k), static_cast<std::uint32_t>(rng.next()), v));
  auto pick = [&](std::initializer_list<Kind> kinds) {
    const Kind kind = *(kinds.begin() + rng.range(0, static_cast<int>(kinds.size()) - 1));
    return first + static_cast<std::int32_t>(kind) * kVariants + rng.range(0, kVariants - 1);
  };
  // Per instance: its texture, metres per repeat, and a random offset of the pattern.
  std::vector<std::int32_t> texture(scene.instances.size(), -1);
  std::vector<float> repeat(scene.instances.size(), 1.0f);
  std::vector<Vector2f> offset(scene.instances.size(), Vector2f::Zero());
  for (std::size_t i = 0; i < scene.instances.size(); ++i) {
    Instance& inst = scene.instances[i];
    const RoomKind room = inst.room >= 0 ? scene.rooms[static_cast<std::size_t>(inst.room)].kind : RoomKind::kHallway;
    const bool wet = room == RoomKind::kBathroom || room == RoomKind::kKitchen || room == RoomKind::kLaundry;
    std::int32_t tex = -1;
    if (inst.category == category::kFloor)
      tex = wet ? pick({Kind::kTiles}) : room == RoomKind::kBedroom ? pick({Kind::kCarpet, Kind::kWood}) : pick({Kind::kWood, Kind::kWood, Kind::kTiles, Kind::kCarpet});
    else if (inst.category == category::kWall)
      tex = wet && rng.chance(0.5f) ? pick({Kind::kTiles}) : pick({Kind::kWallpaper, Kind::kPlaster});
    else if (inst.category == category::kCeiling)
      tex = pick({Kind::kPlaster});
    else if (inst.category != category::kWindow && inst.category != category::kLighting && inst.category != category::kMirror)
      tex = pick({Kind::kWood, Kind::kFabric, Kind::kPlaster, Kind::kCarpet});
    texture[i] = tex;
    if (tex < 0) continue;
    const int kind = (tex - first) / kVariants;
    repeat[i] = kRepeat[kind] * rng.uniform(0.8f, 1.25f);
    offset[i] = {rng.uniform(), rng.uniform()};
    // Structure keeps its pale colours; everything else draws from the shared palette.
    if (!is_structure(inst.category)) inst.material.color = palette_colour(rng);
    inst.material.pattern = Pattern::kPlain;
  }
  scene.uvs.assign(scene.positions.size(), Vector2f::Zero());
  scene.triangle_texture.assign(scene.triangles.size(), -1);
  for (std::size_t t = 0; t < scene.triangles.size(); ++t) {
    const auto inst = static_cast<std::size_t>(scene.triangle_instance[t]);
    if (texture[inst] < 0) continue;
    scene.triangle_texture[t] = texture[inst];
    const auto& tri = scene.triangles[t];
    const Vector3f n = (scene.positions[tri[1]] - scene.positions[tri[0]]).cross(scene.positions[tri[2]] - scene.positions[tri[0]]);
    // Planar projection along the normal's dominant axis: a box's faces each get a flat map, and
    // the two triangles of a quad share their corners' coordinates.
    const int axis = std::abs(n.x()) >= std::abs(n.y()) && std::abs(n.x()) >= std::abs(n.z()) ? 0
                     : std::abs(n.y()) >= std::abs(n.z())                                    ? 1 : 2;
    const int a = axis == 0 ? 2 : 0, b = axis == 1 ? 2 : 1;
    for (auto v : tri) {
      const Vector3f& p = scene.positions[v];
      scene.uvs[v] = Vector2f(p[a] / repeat[inst], p[b] / repeat[inst]) + offset[inst];
    }
  }
}

}  // namespace segnav::sim::procgen
