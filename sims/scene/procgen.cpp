// Procedural apartments (see procgen.h). The pipeline is: split a rectangle into rooms (a BSP
// over the apartment outline, so the outer boundary is closed by construction), give the rooms
// kinds, join them by a spanning tree of shared walls with a doorway per tree edge, build walls,
// floors and ceilings per room, then furnish each room by its kind.
//
// Furniture is placed through one gate (Furnisher::place) that rejects anything leaving the room,
// overlapping another object (except its declared support), entering a doorway's clearance zone,
// or cutting the room's free floor (rasterised on a 5 cm grid for a 0.18 m agent) so that the
// doorways are no longer connected. Every object is built from axis-aligned boxes and rotated in
// quarter turns only, so its footprint is exactly the bounding box of its triangles (the tests
// check that) and no trigonometry enters the geometry.
//
// Determinism: one splitmix64 stream per scene, floats taken from its raw bits (no <random>
// distributions, whose outputs differ between standard libraries).
#include "sims/scene/procgen.h"

#include <string>

#include "sims/scene/procgen_furnisher.h"

namespace segnav::sim {
namespace procgen {

// ---- Structure ---------------------------------------------------------------------------

// One room's half of its walls (the half towards its inside, plus the outer half on the
// apartment boundary), so that every wall triangle belongs to exactly one room.
void build_room_structure(Scene& scene, Rng& rng, const ApartmentConfig& c, const Layout& L, int r) {
  const Rect& rect = L.rooms[r];
  const float t = c.wall_thickness, h = c.wall_height;
  const std::string& name = scene.rooms[r].name;

  Instance floor{name + "/floor_0", category::kFloor, r, random_material(rng, 0.05f, 0.6f, 0.3f, 0.9f)};
  floor.material.pattern = rng.chance(0.4f) ? Pattern::kGrain : rng.chance(0.5f) ? Pattern::kChecker : floor.material.pattern;
  const int fi = scene.add_instance(floor);
  // Tiled floor: flat quads, each with a slightly different grey, as parquet or tiles would.
  const int nx = std::max(1, static_cast<int>(std::ceil(rect.w() / kFloorTile)));
  const int nz = std::max(1, static_cast<int>(std::ceil(rect.d() / kFloorTile)));
  for (int k = 0; k < nz; ++k)
    for (int i = 0; i < nx; ++i) {
      const float x0 = rect.x0 + rect.w() * static_cast<float>(i) / static_cast<float>(nx);
      const float x1 = i + 1 == nx ? rect.x1 : rect.x0 + rect.w() * static_cast<float>(i + 1) / static_cast<float>(nx);
      const float z0 = rect.z0 + rect.d() * static_cast<float>(k) / static_cast<float>(nz);
      const float z1 = k + 1 == nz ? rect.z1 : rect.z0 + rect.d() * static_cast<float>(k + 1) / static_cast<float>(nz);
      scene.add_quad(fi, {x0, 0, z0}, {x0, 0, z1}, {x1, 0, z1}, {x1, 0, z0},
                     Vector3f::Constant(rng.uniform(0.88f, 1.0f)));
    }
  const int ci = scene.add_instance({name + "/ceiling_0", category::kCeiling, r,
                                     random_material(rng, 0.0f, 0.15f, 0.8f, 0.98f)});
  scene.add_quad(ci, {rect.x0, h, rect.z0}, {rect.x1, h, rect.z0}, {rect.x1, h, rect.z1},
                 {rect.x0, h, rect.z1}, Vector3f::Constant(1.0f));

  Material wm = random_material(rng, 0.0f, 0.45f, 0.5f, 0.95f);
  const int wi = scene.add_instance({name + "/wall_0", category::kWall, r, wm});
  auto wall_box = [&](int side, float a, float b, float p0, float p1, float y0, float y1) {
    if (b - a < kEps || y1 - y0 < kEps) return;
    Vector3f lo, hi;
    if (side % 2 == 0) { lo = {a, y0, std::min(p0, p1)}; hi = {b, y1, std::max(p0, p1)}; }
    else { lo = {std::min(p0, p1), y0, a}; hi = {std::max(p0, p1), y1, b}; }
    scene.add_box(wi, (lo + hi) * 0.5f, (hi - lo) * 0.5f, 0.0f, Vector3f::Constant(1.0f));
  };
  int door_count = 0;
  const Material door_material = random_material(rng);
  for (int side = 0; side < 4; ++side) {
    const float line = side == 0 ? rect.z0 : side == 1 ? rect.x1 : side == 2 ? rect.z1 : rect.x0;
    const float inward = (side == 0 || side == 3) ? 1.0f : -1.0f;
    const float a = side % 2 == 0 ? rect.x0 : rect.z0, b = side % 2 == 0 ? rect.x1 : rect.z1;
    std::vector<Door> doors;
    for (const auto& d : L.doors[r])
      if (d.side == side) doors.push_back(d);
    std::sort(doors.begin(), doors.end(), [](const Door& x, const Door& y) { return x.lo < y.lo; });
    float cursor = a;
    for (const auto& d : doors) {
      // Casing around the opening on this room's face of the wall.
      const float face = line + inward * t / 2, cw = 0.07f, cd = 0.02f;
      const int di = scene.add_instance({name + "/door_" + std::to_string(door_count++), category::kDoor, r, door_material});
      auto casing = [&](float p, float q, float y0, float y1) {
        Vector3f lo, hi;
        if (side % 2 == 0) { lo = {p, y0, std::min(face, face + inward * cd)}; hi = {q, y1, std::max(face, face + inward * cd)}; }
        else { lo = {std::min(face, face + inward * cd), y0, p}; hi = {std::max(face, face + inward * cd), y1, q}; }
        scene.add_box(di, (lo + hi) * 0.5f, (hi - lo) * 0.5f, 0.0f, Vector3f::Constant(0.9f));
      };
      casing(d.lo - cw, d.lo, 0, c.door_height + cw);
      casing(d.hi, d.hi + cw, 0, c.door_height + cw);
      casing(d.lo, d.hi, c.door_height, c.door_height + cw);
      wall_box(side, cursor, d.lo, line, line + inward * t / 2, 0, h);
      wall_box(side, d.lo, d.hi, line, line + inward * t / 2, c.door_height, h);  // lintel
      cursor = d.hi;
    }
    wall_box(side, cursor, b, line, line + inward * t / 2, 0, h);
    const float outer = side == 0 ? L.outline.z0 : side == 1 ? L.outline.x1 : side == 2 ? L.outline.z1 : L.outline.x0;
    if (std::abs(line - outer) < kEps)
      wall_box(side, a - t / 2, b + t / 2, line, line - inward * t / 2, 0, h);
  }
}

}  // namespace procgen

using namespace procgen;

std::string apartment_name(std::uint64_t seed) { return "apt_" + std::to_string(seed); }

Scene generate_apartment(std::uint64_t seed, const ApartmentConfig& config) {
  const auto& c = config;
  SEGNAV_CHECK(c.rooms >= 0 && c.rooms <= 6,
               "generate_apartment: rooms = " + std::to_string(c.rooms) +
                   "; use 1..6, or 0 to draw the count from the seed");
  SEGNAV_CHECK(c.wall_thickness > 0 && c.wall_thickness < 0.5f,
               "generate_apartment: wall_thickness must be in (0, 0.5) m");
  SEGNAV_CHECK(c.door_height > 1.0f && c.door_height < c.wall_height && c.wall_height <= 4.0f,
               "generate_apartment: need 1 < door_height < wall_height <= 4 m");
  SEGNAV_CHECK(c.door_width >= 2 * kAgentRadius + 0.1f,
               "generate_apartment: door_width must be at least " +
                   std::to_string(2 * kAgentRadius + 0.1f) + " m for the agent to pass");
  SEGNAV_CHECK(c.min_room_size >= 2.0f && c.max_room_size >= c.min_room_size &&
                   c.max_room_size <= 12.0f,
               "generate_apartment: need 2 <= min_room_size <= max_room_size <= 12 m");
  SEGNAV_CHECK(c.door_width + 2 * (c.wall_thickness / 2 + kDoorCornerMargin) <= c.min_room_size,
               "generate_apartment: door_width is too large for min_room_size");

  Rng rng(seed);
  int n = c.rooms;
  if (n == 0) {
    // More mid-sized apartments than studios.
    constexpr int kWeights[6] = {1, 2, 3, 3, 3, 2};
    int pick = rng.range(0, 13);
    n = 1;
    while (pick >= kWeights[n - 1]) pick -= kWeights[n++ - 1];
  }
  const Layout layout = make_layout(rng, n, c);

  Scene scene;
  scene.name = apartment_name(seed);
  std::array<int, kRoomKindCount> per_kind{};
  for (int r = 0; r < n; ++r) {
    Room room;
    room.kind = layout.kinds[r];
    room.name = std::string(room_kind_name(room.kind)) + "_" +
                std::to_string(++per_kind[static_cast<int>(room.kind)]);
    room.min_xz = {layout.rooms[r].x0, layout.rooms[r].z0};
    room.max_xz = {layout.rooms[r].x1, layout.rooms[r].z1};
    scene.rooms.push_back(room);
  }
  for (int r = 0; r < n; ++r) {
    build_room_structure(scene, rng, c, layout, r);
    const Rect& rect = layout.rooms[r];
    const float ht = c.wall_thickness / 2;
    const Rect inner{rect.x0 + ht, rect.z0 + ht, rect.x1 - ht, rect.z1 - ht};
    const std::array<bool, 4> outer = {std::abs(rect.z0 - layout.outline.z0) < kEps,
                                       std::abs(rect.x1 - layout.outline.x1) < kEps,
                                       std::abs(rect.z1 - layout.outline.z1) < kEps,
                                       std::abs(rect.x0 - layout.outline.x0) < kEps};
    furnish_room(scene, rng, c, r, inner, layout.doors[r], outer, layout.kinds[r]);
  }
  procgen::place_atypically(scene, layout, c.atypical_fraction, seed);
  procgen::clutter_rooms(scene, rng, c, layout);
  if (c.lights) procgen::light_rooms(scene, c, seed);
  if (c.textures) procgen::texture_scene(scene, seed);
  return scene;
}

Scene generate_preset(const std::string& preset, std::uint64_t seed, int rooms, float atypical_fraction) {
  SEGNAV_CHECK(atypical_fraction >= 0 && atypical_fraction <= 1,
               "atypical fraction " + std::to_string(atypical_fraction) + " is outside [0, 1]");
  if (preset == "apartment") {
    ApartmentConfig c;
    c.rooms = rooms;
    c.atypical_fraction = atypical_fraction;
    return generate_apartment(seed, c);
  }
  if (preset == "house") {
    HouseConfig c;
    c.rooms = rooms;
    c.atypical_fraction = atypical_fraction;
    return generate_house(seed, c);
  }
  throw Error("unknown scene preset '" + preset + "': use " + kScenePresets);
}

}  // namespace segnav::sim
