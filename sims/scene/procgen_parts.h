// Private to the generator (procgen*.cpp): the random stream, geometry helpers, object models,
// the room layout and the furnishing entry point shared by the generator's files. Every file that
// includes it is compiled with -ffp-contract=off (sims/CMakeLists.txt), so a seed gives the same
// scene on every CPU.
#pragma once

#include <Eigen/Core>
#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <vector>

#include "sims/core/check.h"
#include "sims/scene/procgen.h"

namespace segnav::sim::procgen {

using Eigen::Vector2f;
using Eigen::Vector3f;

// The navigation agent the free-floor check is made for (Habitat's ObjectNav agent radius), and
// the height slab in which geometry obstructs it.
inline constexpr float kAgentRadius = 0.18f;
inline constexpr float kSlabLow = 0.05f;
inline constexpr float kSlabHigh = 1.5f;
inline constexpr float kGridCell = 0.05f;
// Share of a room's free floor that must stay in one piece with its doorways.
inline constexpr float kMinConnectedFloor = 0.8f;
// Clearance kept free of furniture in front of a doorway: depth into the room, and extra width on
// each side of the opening.
inline constexpr float kDoorClearDepth = 1.0f;
inline constexpr float kDoorClearSide = 0.1f;
// Distance kept between a doorway and the perpendicular walls at the ends of a shared wall.
inline constexpr float kDoorCornerMargin = 0.15f;
inline constexpr float kFloorTile = 0.2f;
// With ApartmentConfig::reachable_goals, free floor this close to every goal object stays joined
// to the doorways: under the 1 m success distance, with room for the grid's coarseness.
inline constexpr float kGoalReach = 0.8f;
inline constexpr float kEps = 1e-4f;

// splitmix64: tiny, fast, and the same sequence everywhere.
class Rng {
 public:
  explicit Rng(std::uint64_t seed) : state_(seed ^ 0x5e6a7a11d0c0ffeeULL) {}
  std::uint64_t next() {
    std::uint64_t z = (state_ += 0x9e3779b97f4a7c15ULL);
    z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ULL;
    z = (z ^ (z >> 27)) * 0x94d049bb133111ebULL;
    return z ^ (z >> 31);
  }
  // [0, 1) from the top 24 bits: exactly representable, so identical on every machine.
  float uniform() { return static_cast<float>(next() >> 40) * 0x1.0p-24f; }
  float uniform(float lo, float hi) { return lo + (hi - lo) * uniform(); }
  // Inclusive integer range.
  int range(int lo, int hi) {
    return lo + static_cast<int>(next() % static_cast<std::uint64_t>(hi - lo + 1));
  }
  bool chance(float p) { return uniform() < p; }

 private:
  std::uint64_t state_;
};

struct Rect {
  float x0 = 0, z0 = 0, x1 = 0, z1 = 0;
  float w() const { return x1 - x0; }
  float d() const { return z1 - z0; }
  float area() const { return w() * d(); }
};

struct Aabb {
  Vector3f min{0, 0, 0};
  Vector3f max{0, 0, 0};
};

inline bool overlaps(const Aabb& a, const Aabb& b) {
  for (int k = 0; k < 3; ++k)
    if (a.min[k] >= b.max[k] - kEps || b.min[k] >= a.max[k] - kEps) return false;
  return true;
}

inline bool in_slab(const Aabb& a) { return a.min.y() < kSlabHigh && a.max.y() > kSlabLow; }

// Sides of a room: 0 = the z-min wall, 1 = x-max, 2 = z-max, 3 = x-min. An object standing
// against side s is turned s quarter turns, so that its front (local +z) faces into the room.
inline Vector2f rotate(int quarter, Vector2f v) {
  switch (quarter & 3) {
    case 0: return v;
    case 1: return {-v.y(), v.x()};
    case 2: return {-v.x(), -v.y()};
    default: return {v.y(), -v.x()};
  }
}
inline Vector2f front_dir(int quarter) { return rotate(quarter, {0, 1}); }
inline Vector2f right_dir(int quarter) { return rotate(quarter, {1, 0}); }
inline int quarter_facing(Vector2f dir) {
  for (int q = 0; q < 4; ++q)
    if ((front_dir(q) - dir).squaredNorm() < 1e-6f) return q;
  SEGNAV_ASSERT(false);
  return 0;
}

inline Vector3f hsv(float h, float s, float v) {
  h = (h - std::floor(h)) * 6.0f;
  const int i = std::min(static_cast<int>(h), 5);
  const float f = h - static_cast<float>(i);
  const float p = v * (1 - s), q = v * (1 - s * f), t = v * (1 - s * (1 - f));
  switch (i) {
    case 0: return {v, t, p};
    case 1: return {q, v, p};
    case 2: return {p, v, t};
    case 3: return {p, q, v};
    case 4: return {t, p, v};
    default: return {v, p, q};
  }
}

// Any hue for every category, so that colour alone never gives a category away.
inline Material random_material(Rng& rng, float s_lo = 0.05f, float s_hi = 0.8f, float v_lo = 0.25f,
                         float v_hi = 0.95f) {
  Material m;
  m.color = hsv(rng.uniform(), rng.uniform(s_lo, s_hi), rng.uniform(v_lo, v_hi));
  m.color2 = hsv(rng.uniform(), rng.uniform(0.0f, 0.8f), rng.uniform(0.2f, 0.95f));
  const float p = rng.uniform();
  m.pattern = p < 0.4f   ? Pattern::kPlain
              : p < 0.6f ? Pattern::kChecker
              : p < 0.8f ? Pattern::kStripes
                         : Pattern::kGrain;
  m.pattern_scale = rng.uniform(0.04f, 0.5f);
  return m;
}

// An object in its own frame: centred on x = 0, front towards +z, bottom at y = 0.
// A part is a box, or an upright 12-sided prism inscribed in that box (legs, pots, lamp shades).
// The prism has vertices on the box's side midpoints, so the part's bounds stay exact.
struct Part {
  Vector3f lo, hi;
  float shade;  // vertex grey level: multiplies the material, so parts of one object differ
  bool round = false;
};

struct Model {
  CategoryId category = category::kMisc;
  std::vector<Part> parts;
  void add(Vector3f lo, Vector3f hi, float shade = 1.0f) { parts.push_back({lo, hi, shade}); }
  // A box given by its centre in x/z and its y range.
  void add_c(float cx, float cz, float hx, float hz, float y0, float y1, float shade = 1.0f) {
    add({cx - hx, y0, cz - hz}, {cx + hx, y1, cz + hz}, shade);
  }
  void add_round(float cx, float cz, float rx, float rz, float y0, float y1, float shade = 1.0f) {
    parts.push_back({{cx - rx, y0, cz - rz}, {cx + rx, y1, cz + rz}, shade, true});
  }
  Aabb bounds() const {
    Aabb b{parts.front().lo, parts.front().hi};
    for (const auto& p : parts) {
      b.min = b.min.cwiseMin(p.lo);
      b.max = b.max.cwiseMax(p.hi);
    }
    return b;
  }
  float width() const { auto b = bounds(); return b.max.x() - b.min.x(); }
  float depth() const { auto b = bounds(); return b.max.z() - b.min.z(); }
  float height() const { return bounds().max.y(); }
};

// ±20 % size variation around a nominal dimension.
inline float vary(Rng& rng, float nominal) { return nominal * rng.uniform(0.8f, 1.2f); }

inline void add_legs(Model& m, float hx, float hz, float h, float t, float shade = 0.6f) {
  for (float sx : {-1.0f, 1.0f})
    for (float sz : {-1.0f, 1.0f})
      m.add_round(sx * (hx - t / 2), sz * (hz - t / 2), t / 2, t / 2, 0, h, shade);
}

// The unit circle at 30° steps, as literals: no libm call, so the same bits everywhere.
inline constexpr float kCircle[12][2] = {
    {1.0f, 0.0f},         {0.8660254f, 0.5f},   {0.5f, 0.8660254f},   {0.0f, 1.0f},
    {-0.5f, 0.8660254f},  {-0.8660254f, 0.5f},  {-1.0f, 0.0f},        {-0.8660254f, -0.5f},
    {-0.5f, -0.8660254f}, {0.0f, -1.0f},        {0.5f, -0.8660254f},  {0.8660254f, -0.5f}};

inline void add_prism(Scene& scene, int instance, const Vector3f& lo, const Vector3f& hi,
               const Vector3f& color) {
  const Vector3f c = (lo + hi) * 0.5f, r = (hi - lo) * 0.5f;
  auto at = [&](int i, float y) {
    return Vector3f(c.x() + r.x() * kCircle[i % 12][0], y, c.z() + r.z() * kCircle[i % 12][1]);
  };
  const Vector3f top(c.x(), hi.y(), c.z()), bottom(c.x(), lo.y(), c.z());
  for (int i = 0; i < 12; ++i) {
    scene.add_quad(instance, at(i + 1, lo.y()), at(i, lo.y()), at(i, hi.y()), at(i + 1, hi.y()), color);
    scene.add_triangle(instance, top, at(i + 1, hi.y()), at(i, hi.y()), color);
    scene.add_triangle(instance, bottom, at(i, lo.y()), at(i + 1, lo.y()), color);
  }
}

// ---- Object models (procgen_objects.cpp) -----------------------------------------------

struct Bed {
  Model model;
  float top = 0;  // mattress top
  float length = 0, width = 0, headboard = 0;
};
struct Sofa {
  Model model;
  float seat = 0;           // seat top
  float seat_z0 = 0, seat_z1 = 0, inner_w = 0;
};
struct Shelf {
  Model model;
  std::vector<float> boards;  // tops of the boards, where things stand
  float spacing = 0, inner_w = 0, depth = 0;
};
struct Counter {
  Model model;
  float height = 0, length = 0, depth = 0;
};

Bed make_bed(Rng& rng, bool allow_double);
Model make_pillow(Rng& rng, float max_w);
Model make_drawers(float w, float d, float h, int drawers);
Model make_lamp(Rng& rng, bool floor);
Model make_wardrobe(Rng& rng, float max_h);
Model make_picture(Rng& rng);
Model make_plant(Rng& rng, bool small);
Model make_chair(Rng& rng);
Model make_armchair(Rng& rng);
Model make_office_chair(Rng& rng);
Sofa make_sofa(Rng& rng, float max_w);
Model make_table(float w, float d, float h, bool shelf);
Model make_low_cabinet(Rng& rng, float w, float d, float h);
Model make_tv(Rng& rng, float max_w);
Model make_monitor(Rng& rng);
Shelf make_shelving(Rng& rng, float max_h, bool narrow);
Model make_books(Rng& rng, const Shelf& shelf);
Model make_toilet(Rng& rng);
Model make_basin(Rng& rng, float max_w, float max_d);
Model make_pedestal_sink(Rng& rng);
Model make_mirror(Rng& rng, float w);
Model make_bathtub(Rng& rng);
Model make_shower(Rng& rng, float max_h);
Model make_towel(Rng& rng);
Counter make_counter(Rng& rng, float length);
Model make_cooktop(Rng& rng);
Model make_fridge(Rng& rng, float max_h);
Model make_microwave(Rng& rng);
Model make_upper_cabinet(Rng& rng, float w, float h);
Model make_bowl(Rng& rng);
Model make_clutter(Rng& rng, float w, float d, float max_h);
Model make_bench(Rng& rng);
Model make_window(Rng& rng, float w, float h);
Model make_curtain(Rng& rng, float h);
Model make_ceiling_lamp(Rng& rng);

// ---- More designs of the goal categories (procgen_designs.cpp) ------------------------
// With c.varied_designs off each is the apartment's one design, drawing the same numbers from
// `rng` as before; on, it first draws one of three or more designs.
Bed bed_design(Rng& rng, bool allow_double, const ApartmentConfig& c);
Sofa sofa_design(Rng& rng, float max_w, const ApartmentConfig& c);
Model plant_design(Rng& rng, bool small, const ApartmentConfig& c);
Model toilet_design(Rng& rng, const ApartmentConfig& c);
Model tv_design(Rng& rng, float max_w, const ApartmentConfig& c);
// House clutter: small objects for floors and surfaces (procgen_designs.cpp).
Model make_shoes(Rng& rng);
Model make_toy(Rng& rng);
Model make_box(Rng& rng, float max_w, float max_h);
Model make_book_stack(Rng& rng, float max_w);
Model make_bottle(Rng& rng, float max_h);
Model make_rug(Rng& rng, float max_w, float max_d);
Model make_stool(Rng& rng);
Model make_washer(Rng& rng);
Model make_basket(Rng& rng);

// Procedural textures on every surface (procgen_textures.cpp).
void texture_scene(Scene& scene, std::uint64_t seed);

// ---- Layout (procgen_layout.cpp) --------------------------------------------------------

struct Door {
  int side;      // side of the room it is cut in
  float lo, hi;  // along that side (x for sides 0/2, z for sides 1/3)
};
struct Layout {
  Rect outline;
  std::vector<Rect> rooms;
  std::vector<RoomKind> kinds;
  std::vector<std::vector<Door>> doors;  // per room
};

// Splits the apartment outline into n rooms, gives them kinds and joins them by doorways.
Layout make_layout(Rng& rng, int n, const ApartmentConfig& c);
// A house's corridor and wings (procgen_house.cpp), and the sides of room r that face outside.
Layout make_house_layout(Rng& rng, int n, const HouseConfig& c);
std::array<bool, 4> outer_sides(const Layout& layout, int r);

// ---- Furnishing (procgen_furnishing.cpp) ------------------------------------------------

// Moves a `fraction` of the beds, toilets and sofas (with what lies on them) into rooms of other
// kinds, drawn from their own random stream (procgen_atypical.cpp).
void place_atypically(Scene& scene, const Layout& layout, float fraction, std::uint64_t seed);

// Furnishes room `room` (its inner rectangle, doorways, and which sides are outer walls) by its
// kind, then adds its windows and lights.
void furnish_room(Scene& scene, Rng& rng, const ApartmentConfig& c, int room, const Rect& inner,
                  const std::vector<Door>& doors, const std::array<bool, 4>& outer, RoomKind kind);
// Adds c.clutter_per_room small objects (on average) to every room, around what stands there.
void clutter_rooms(Scene& scene, Rng& rng, const ApartmentConfig& c, const Layout& layout);

}  // namespace segnav::sim::procgen
