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

#include <algorithm>
#include <cmath>
#include <string>

#include "sims/core/check.h"

namespace segnav::sim {
namespace {

using Eigen::Vector2f;
using Eigen::Vector3f;

// The navigation agent the free-floor check is made for (Habitat's ObjectNav agent radius), and
// the height slab in which geometry obstructs it.
constexpr float kAgentRadius = 0.18f;
constexpr float kSlabLow = 0.05f;
constexpr float kSlabHigh = 1.5f;
constexpr float kGridCell = 0.05f;
// Share of a room's free floor that must stay in one piece with its doorways.
constexpr float kMinConnectedFloor = 0.8f;
// Clearance kept free of furniture in front of a doorway: depth into the room, and extra width on
// each side of the opening.
constexpr float kDoorClearDepth = 1.0f;
constexpr float kDoorClearSide = 0.1f;
// Distance kept between a doorway and the perpendicular walls at the ends of a shared wall.
constexpr float kDoorCornerMargin = 0.15f;
constexpr float kFloorTile = 0.2f;
constexpr float kEps = 1e-4f;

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

bool overlaps(const Aabb& a, const Aabb& b) {
  for (int k = 0; k < 3; ++k)
    if (a.min[k] >= b.max[k] - kEps || b.min[k] >= a.max[k] - kEps) return false;
  return true;
}

bool in_slab(const Aabb& a) { return a.min.y() < kSlabHigh && a.max.y() > kSlabLow; }

// Sides of a room: 0 = the z-min wall, 1 = x-max, 2 = z-max, 3 = x-min. An object standing
// against side s is turned s quarter turns, so that its front (local +z) faces into the room.
Vector2f rotate(int quarter, Vector2f v) {
  switch (quarter & 3) {
    case 0: return v;
    case 1: return {-v.y(), v.x()};
    case 2: return {-v.x(), -v.y()};
    default: return {v.y(), -v.x()};
  }
}
Vector2f front_dir(int quarter) { return rotate(quarter, {0, 1}); }
Vector2f right_dir(int quarter) { return rotate(quarter, {1, 0}); }
int quarter_facing(Vector2f dir) {
  for (int q = 0; q < 4; ++q)
    if ((front_dir(q) - dir).squaredNorm() < 1e-6f) return q;
  SEGNAV_ASSERT(false);
  return 0;
}

Vector3f hsv(float h, float s, float v) {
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
Material random_material(Rng& rng, float s_lo = 0.05f, float s_hi = 0.8f, float v_lo = 0.25f,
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
float vary(Rng& rng, float nominal) { return nominal * rng.uniform(0.8f, 1.2f); }

void add_legs(Model& m, float hx, float hz, float h, float t, float shade = 0.6f) {
  for (float sx : {-1.0f, 1.0f})
    for (float sz : {-1.0f, 1.0f})
      m.add_round(sx * (hx - t / 2), sz * (hz - t / 2), t / 2, t / 2, 0, h, shade);
}

// The unit circle at 30° steps, as literals: no libm call, so the same bits everywhere.
constexpr float kCircle[12][2] = {
    {1.0f, 0.0f},         {0.8660254f, 0.5f},   {0.5f, 0.8660254f},   {0.0f, 1.0f},
    {-0.5f, 0.8660254f},  {-0.8660254f, 0.5f},  {-1.0f, 0.0f},        {-0.8660254f, -0.5f},
    {-0.5f, -0.8660254f}, {0.0f, -1.0f},        {0.5f, -0.8660254f},  {0.8660254f, -0.5f}};

void add_prism(Scene& scene, int instance, const Vector3f& lo, const Vector3f& hi,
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

// ---- Object builders ---------------------------------------------------------------------

struct Bed {
  Model model;
  float top = 0;  // mattress top
  float length = 0, width = 0, headboard = 0;
};

Bed make_bed(Rng& rng, bool allow_double) {
  Bed b;
  Model& m = b.model;
  m.category = category::kBed;
  const bool dbl = allow_double && rng.chance(0.6f);
  const float w = dbl ? rng.uniform(1.4f, 1.8f) : rng.uniform(0.9f, 1.1f);
  const float l = rng.uniform(1.9f, 2.15f);
  const float fh = rng.uniform(0.25f, 0.38f), mt = rng.uniform(0.16f, 0.25f);
  const float hb = rng.uniform(0.85f, 1.2f);
  const float z0 = -l / 2;
  m.add({-w / 2 - 0.03f, 0, z0}, {w / 2 + 0.03f, hb, z0 + 0.06f}, 0.8f);  // headboard
  add_legs(m, w / 2, l / 2, 0.1f, 0.06f);
  m.add({-w / 2, 0.1f, z0 + 0.06f}, {w / 2, fh, l / 2}, 0.7f);                    // frame
  m.add({-w / 2 + 0.02f, fh, z0 + 0.08f}, {w / 2 - 0.02f, fh + mt, l / 2 - 0.02f}, 1.0f);
  m.add({-w / 2, fh + mt, z0 + 0.55f}, {w / 2, fh + mt + 0.03f, l / 2}, 0.9f);    // blanket
  b.top = fh + mt;
  b.length = l;
  b.width = w;
  b.headboard = hb;
  return b;
}

Model make_pillow(Rng& rng, float max_w) {
  Model m;
  m.category = category::kCushion;
  const float w = std::min(max_w, rng.uniform(0.45f, 0.6f));
  m.add_c(0, 0, w / 2, rng.uniform(0.15f, 0.2f), 0, rng.uniform(0.08f, 0.14f));
  return m;
}

Model make_drawers(float w, float d, float h, int drawers) {
  Model m;
  m.category = category::kChestOfDrawers;
  m.add({-w / 2, 0.05f, -d / 2}, {w / 2, h, d / 2 - 0.015f}, 1.0f);
  m.add({-w / 2 + 0.02f, 0, -d / 2 + 0.02f}, {w / 2 - 0.02f, 0.05f, d / 2 - 0.04f}, 0.5f);
  const float dh = (h - 0.08f) / static_cast<float>(drawers);
  for (int i = 0; i < drawers; ++i) {
    const float y0 = 0.06f + dh * static_cast<float>(i);
    m.add({-w / 2 + 0.02f, y0 + 0.01f, d / 2 - 0.015f}, {w / 2 - 0.02f, y0 + dh - 0.01f, d / 2},
          0.85f);
  }
  return m;
}

Model make_lamp(Rng& rng, bool floor) {
  Model m;
  m.category = category::kLighting;
  const float h = floor ? rng.uniform(1.35f, 1.7f) : rng.uniform(0.3f, 0.5f);
  const float base = floor ? rng.uniform(0.14f, 0.18f) : rng.uniform(0.05f, 0.08f);
  const float shade = floor ? rng.uniform(0.16f, 0.24f) : rng.uniform(0.1f, 0.15f);
  const float sh = floor ? rng.uniform(0.25f, 0.35f) : rng.uniform(0.14f, 0.2f);
  m.add_round(0, 0, base, base, 0, 0.03f, 0.5f);
  m.add_round(0, 0, 0.015f, 0.015f, 0.03f, h - sh, 0.6f);
  m.add_round(0, 0, shade, shade, h - sh, h, 1.0f);
  return m;
}

Model make_wardrobe(Rng& rng, float max_h) {
  Model m;
  m.category = category::kCabinet;
  const float w = rng.uniform(0.8f, 1.6f), d = rng.uniform(0.52f, 0.62f);
  const float h = std::min(max_h, rng.uniform(1.8f, 2.2f));
  m.add({-w / 2, 0, -d / 2}, {w / 2, h, d / 2 - 0.02f}, 1.0f);
  const int doors = w > 1.2f ? 3 : 2;
  const float dw = (w - 0.02f) / static_cast<float>(doors);
  for (int i = 0; i < doors; ++i) {
    const float x0 = -w / 2 + 0.01f + dw * static_cast<float>(i);
    m.add({x0 + 0.005f, 0.08f, d / 2 - 0.02f}, {x0 + dw - 0.005f, h - 0.02f, d / 2}, 0.85f);
  }
  return m;
}

Model make_picture(Rng& rng) {
  Model m;
  m.category = category::kPicture;
  const float w = rng.uniform(0.35f, 1.0f), h = rng.uniform(0.3f, 0.8f);
  m.add({-w / 2, 0, -0.015f}, {w / 2, h, 0.01f}, 0.5f);                           // frame
  m.add({-w / 2 + 0.04f, 0.04f, 0.01f}, {w / 2 - 0.04f, h - 0.04f, 0.015f}, 1.0f);  // canvas
  return m;
}

Model make_plant(Rng& rng, bool small) {
  Model m;
  m.category = category::kPlant;
  const float pot = small ? rng.uniform(0.06f, 0.1f) : rng.uniform(0.11f, 0.2f);
  const float ph = small ? rng.uniform(0.08f, 0.14f) : rng.uniform(0.22f, 0.45f);
  const float h = small ? rng.uniform(0.2f, 0.35f) : rng.uniform(0.6f, 1.5f);
  m.add_round(0, 0, pot, pot, 0, ph, 0.6f);
  m.add_round(0, 0, pot * 0.85f, pot * 0.85f, ph, ph + 0.02f, 0.3f);  // soil
  m.add_round(0, 0, 0.012f, 0.012f, ph, ph + (h - ph) * 0.7f, 0.5f);   // stem
  const int leaves = small ? rng.range(4, 8) : rng.range(10, 22);
  const float spread = small ? pot * 1.6f : std::max(pot * 1.8f, 0.25f);
  for (int i = 0; i < leaves; ++i) {
    const float y = ph + (h - ph) * rng.uniform(0.2f, 0.9f);
    const float cx = rng.uniform(-spread, spread) * 0.7f, cz = rng.uniform(-spread, spread) * 0.7f;
    const float lx = rng.uniform(0.03f, spread * 0.5f), lz = rng.uniform(0.03f, spread * 0.5f);
    const float ly = rng.uniform(0.01f, 0.05f) * (small ? 0.6f : 1.0f);
    m.add_c(cx, cz, lx, lz, y, std::min(h, y + ly * 2), rng.uniform(0.7f, 1.0f));
  }
  return m;
}

Model make_chair(Rng& rng) {
  Model m;
  m.category = category::kChair;
  const float w = vary(rng, 0.46f), d = vary(rng, 0.46f), sh = rng.uniform(0.42f, 0.48f);
  const float bh = rng.uniform(0.35f, 0.5f);
  add_legs(m, w / 2, d / 2, sh - 0.04f, 0.04f);
  m.add({-w / 2, sh - 0.04f, -d / 2}, {w / 2, sh, d / 2}, 1.0f);
  m.add({-w / 2, sh, -d / 2}, {w / 2, sh + bh, -d / 2 + 0.04f}, 0.9f);
  return m;
}

Model make_armchair(Rng& rng) {
  Model m;
  m.category = category::kChair;
  const float w = vary(rng, 0.8f), d = vary(rng, 0.8f), sh = rng.uniform(0.38f, 0.45f);
  const float arm = 0.12f;
  add_legs(m, w / 2, d / 2, 0.08f, 0.05f, 0.4f);
  m.add({-w / 2, 0.08f, -d / 2}, {w / 2, sh - 0.1f, d / 2}, 0.8f);
  m.add({-w / 2 + arm, sh - 0.1f, -d / 2 + 0.18f}, {w / 2 - arm, sh, d / 2}, 1.0f);
  m.add({-w / 2, sh - 0.1f, -d / 2}, {w / 2, sh + rng.uniform(0.35f, 0.5f), -d / 2 + 0.18f}, 0.9f);
  for (float s : {-1.0f, 1.0f})
    m.add({s > 0 ? w / 2 - arm : -w / 2, sh - 0.1f, -d / 2 + 0.18f},
          {s > 0 ? w / 2 : -w / 2 + arm, sh + 0.18f, d / 2}, 0.85f);
  return m;
}

Model make_office_chair(Rng& rng) {
  Model m;
  m.category = category::kChair;
  const float w = vary(rng, 0.5f), sh = rng.uniform(0.44f, 0.52f);
  m.add_c(0, 0, w / 2, 0.025f, 0, 0.05f, 0.3f);  // star base, as a cross
  m.add_c(0, 0, 0.025f, w / 2, 0, 0.05f, 0.3f);
  m.add_round(0, 0, 0.03f, 0.03f, 0.05f, sh - 0.06f, 0.4f);
  m.add_c(0, 0, w / 2 * 0.9f, w / 2 * 0.9f, sh - 0.06f, sh, 1.0f);
  m.add({-w / 2 * 0.85f, sh, -w / 2 * 0.9f}, {w / 2 * 0.85f, sh + rng.uniform(0.4f, 0.6f),
                                              -w / 2 * 0.9f + 0.06f}, 0.9f);
  return m;
}

struct Sofa {
  Model model;
  float seat = 0;           // seat top
  float seat_z0 = 0, seat_z1 = 0, inner_w = 0;
};

Sofa make_sofa(Rng& rng, float max_w) {
  Sofa s;
  Model& m = s.model;
  m.category = category::kSofa;
  const float w = std::min(max_w, rng.uniform(1.5f, 2.4f)), d = rng.uniform(0.82f, 0.98f);
  const float sh = rng.uniform(0.4f, 0.48f), back = rng.uniform(0.75f, 0.95f);
  const float arm = rng.uniform(0.1f, 0.22f), bd = 0.2f;
  add_legs(m, w / 2, d / 2, 0.08f, 0.05f, 0.3f);
  m.add({-w / 2, 0.08f, -d / 2}, {w / 2, sh - 0.12f, d / 2}, 0.8f);  // base
  m.add({-w / 2, sh - 0.12f, -d / 2}, {w / 2, back, -d / 2 + bd}, 0.9f);
  for (float side : {-1.0f, 1.0f})
    m.add({side > 0 ? w / 2 - arm : -w / 2, sh - 0.12f, -d / 2 + bd},
          {side > 0 ? w / 2 : -w / 2 + arm, sh + 0.15f, d / 2}, 0.85f);
  const int seats = w > 1.9f ? 3 : 2;
  const float iw = w - 2 * arm, sw = iw / static_cast<float>(seats);
  for (int i = 0; i < seats; ++i) {
    const float x0 = -w / 2 + arm + sw * static_cast<float>(i);
    m.add({x0 + 0.005f, sh - 0.12f, -d / 2 + bd}, {x0 + sw - 0.005f, sh, d / 2}, 1.0f);
  }
  s.seat = sh;
  s.seat_z0 = -d / 2 + bd;
  s.seat_z1 = d / 2;
  s.inner_w = iw;
  return s;
}

Model make_table(float w, float d, float h, bool shelf) {
  Model m;
  m.category = category::kTable;
  m.add({-w / 2, h - 0.04f, -d / 2}, {w / 2, h, d / 2}, 1.0f);
  add_legs(m, w / 2 - 0.03f, d / 2 - 0.03f, h - 0.04f, 0.05f);
  if (shelf) m.add({-w / 2 + 0.05f, 0.12f, -d / 2 + 0.05f}, {w / 2 - 0.05f, 0.15f, d / 2 - 0.05f}, 0.8f);
  return m;
}

Model make_low_cabinet(Rng& rng, float w, float d, float h) {
  Model m;
  m.category = category::kCabinet;
  m.add({-w / 2, 0.06f, -d / 2}, {w / 2, h, d / 2 - 0.015f}, 1.0f);
  m.add({-w / 2 + 0.03f, 0, -d / 2 + 0.03f}, {w / 2 - 0.03f, 0.06f, d / 2 - 0.05f}, 0.4f);
  const int doors = std::max(1, static_cast<int>(w / 0.45f));
  const float dw = w / static_cast<float>(doors);
  for (int i = 0; i < doors; ++i) {
    const float x0 = -w / 2 + dw * static_cast<float>(i);
    m.add({x0 + 0.01f, 0.08f, d / 2 - 0.015f}, {x0 + dw - 0.01f, h - 0.02f, d / 2},
          rng.uniform(0.75f, 0.9f));
  }
  return m;
}

Model make_tv(Rng& rng, float max_w) {
  Model m;
  m.category = category::kTvMonitor;
  const float w = std::min(max_w, rng.uniform(0.8f, 1.4f)), h = w * 0.58f;
  m.add_c(0, 0, std::min(0.2f, w / 4), 0.1f, 0, 0.02f, 0.3f);  // foot
  m.add_c(0, -0.02f, 0.03f, 0.02f, 0.02f, 0.1f, 0.3f);          // neck
  m.add({-w / 2, 0.1f, -0.05f}, {w / 2, 0.1f + h, 0.0f}, 0.15f);  // panel
  m.add({-w / 2 + 0.02f, 0.12f, 0.0f}, {w / 2 - 0.02f, 0.08f + h, 0.01f}, 0.05f);  // screen
  return m;
}

Model make_monitor(Rng& rng) {
  Model m;
  m.category = category::kTvMonitor;
  const float w = rng.uniform(0.45f, 0.7f), h = w * 0.6f;
  m.add_c(0, 0, 0.1f, 0.08f, 0, 0.015f, 0.3f);
  m.add_c(0, -0.04f, 0.025f, 0.015f, 0.015f, 0.12f, 0.3f);
  m.add({-w / 2, 0.1f, -0.02f}, {w / 2, 0.1f + h, 0.01f}, 0.1f);
  return m;
}

struct Shelf {
  Model model;
  std::vector<float> boards;  // tops of the boards, where things stand
  float spacing = 0, inner_w = 0, depth = 0;
};

Shelf make_shelving(Rng& rng, float max_h, bool narrow) {
  Shelf s;
  Model& m = s.model;
  m.category = category::kShelving;
  const float w = narrow ? rng.uniform(0.6f, 0.9f) : rng.uniform(0.7f, 1.3f);
  const float d = narrow ? rng.uniform(0.25f, 0.32f) : rng.uniform(0.28f, 0.4f);
  const float h = std::min(max_h, narrow ? rng.uniform(0.8f, 1.2f) : rng.uniform(1.2f, 2.0f));
  const float t = 0.02f;
  m.add({-w / 2, 0, -d / 2}, {-w / 2 + t, h, d / 2}, 0.9f);
  m.add({w / 2 - t, 0, -d / 2}, {w / 2, h, d / 2}, 0.9f);
  m.add({-w / 2 + t, 0, -d / 2}, {w / 2 - t, h, -d / 2 + 0.01f}, 0.7f);  // back
  const int n = std::max(2, static_cast<int>(h / rng.uniform(0.3f, 0.42f)));
  const float gap = (h - t) / static_cast<float>(n);
  for (int i = 0; i <= n; ++i) {
    const float y = gap * static_cast<float>(i);
    m.add({-w / 2 + t, y, -d / 2 + 0.01f}, {w / 2 - t, y + t, d / 2}, 1.0f);
    if (i < n) s.boards.push_back(y + t);
  }
  s.spacing = gap - t;
  s.inner_w = w - 2 * t;
  s.depth = d - 0.01f;
  return s;
}

// Rows of books on the boards of a shelving unit, in the shelving's frame.
Model make_books(Rng& rng, const Shelf& shelf) {
  Model m;
  m.category = category::kObjects;
  const float z0 = -shelf.depth / 2 + 0.015f;
  for (float y : shelf.boards) {
    if (!rng.chance(0.75f)) continue;
    float x = -shelf.inner_w / 2 + rng.uniform(0.0f, 0.15f);
    const float end = shelf.inner_w / 2 - rng.uniform(0.0f, 0.3f);
    while (true) {
      const float bw = rng.uniform(0.02f, 0.05f);
      if (x + bw > end) break;
      const float bh = std::min(shelf.spacing - 0.03f, rng.uniform(0.15f, 0.3f));
      const float bd = std::min(shelf.depth - 0.03f, rng.uniform(0.14f, 0.22f));
      if (bh > 0.05f) m.add({x, y, z0}, {x + bw, y + bh, z0 + bd}, rng.uniform(0.35f, 1.0f));
      x += bw + (rng.chance(0.1f) ? rng.uniform(0.03f, 0.12f) : 0.002f);
    }
  }
  return m;
}

Model make_toilet(Rng& rng) {
  Model m;
  m.category = category::kToilet;
  const float w = vary(rng, 0.38f), l = vary(rng, 0.68f), h = rng.uniform(0.38f, 0.44f);
  const float tank_d = 0.18f, tank_h = rng.uniform(0.7f, 0.85f);
  m.add({-w / 2 + 0.06f, 0, -l / 2 + tank_d}, {w / 2 - 0.06f, h - 0.12f, l / 2 - 0.1f}, 0.9f);
  m.parts.push_back({{-w / 2, h - 0.12f, -l / 2 + tank_d}, {w / 2, h - 0.02f, l / 2}, 1.0f, true});  // bowl
  m.parts.push_back({{-w / 2, h - 0.02f, -l / 2 + tank_d}, {w / 2, h, l / 2}, 0.8f, true});          // seat
  m.add({-w / 2 - 0.02f, h - 0.1f, -l / 2}, {w / 2 + 0.02f, tank_h, -l / 2 + tank_d}, 0.95f);
  return m;
}

Model make_basin(Rng& rng, float max_w, float max_d) {
  Model m;
  m.category = category::kSink;
  const float w = std::min(max_w, rng.uniform(0.4f, 0.6f)), d = std::min(max_d, rng.uniform(0.35f, 0.45f));
  m.add({-w / 2, 0, -d / 2 + 0.06f}, {w / 2, 0.12f, d / 2}, 1.0f);
  m.add_round(0, -d / 2 + 0.03f, 0.02f, 0.02f, 0, 0.22f, 0.4f);  // faucet
  m.add({-0.015f, 0.19f, -d / 2 + 0.03f}, {0.015f, 0.22f, -d / 2 + 0.15f}, 0.4f);
  return m;
}

Model make_pedestal_sink(Rng& rng) {
  Model m;
  m.category = category::kSink;
  const float w = rng.uniform(0.45f, 0.6f), d = rng.uniform(0.38f, 0.48f), h = rng.uniform(0.8f, 0.88f);
  m.add_round(0, -d / 2 + 0.12f, 0.08f, 0.08f, 0, h - 0.15f, 0.8f);
  m.add({-w / 2, h - 0.15f, -d / 2}, {w / 2, h, d / 2}, 1.0f);
  m.add_round(0, -d / 2 + 0.04f, 0.02f, 0.02f, h, h + 0.15f, 0.4f);
  return m;
}

Model make_mirror(Rng& rng, float w) {
  Model m;
  m.category = category::kMirror;
  const float h = rng.uniform(0.5f, 0.9f);
  m.add({-w / 2, 0, -0.01f}, {w / 2, h, 0.02f}, 1.0f);
  return m;
}

Model make_bathtub(Rng& rng) {
  Model m;
  m.category = category::kBathtub;
  const float l = rng.uniform(1.5f, 1.75f), w = rng.uniform(0.7f, 0.8f), h = rng.uniform(0.5f, 0.6f);
  const float t = 0.06f;
  // Long side against the wall: local x is the length.
  m.add({-l / 2, 0, -w / 2}, {l / 2, 0.1f, w / 2}, 0.9f);
  m.add({-l / 2, 0.1f, -w / 2}, {l / 2, h, -w / 2 + t}, 1.0f);
  m.add({-l / 2, 0.1f, w / 2 - t}, {l / 2, h, w / 2}, 1.0f);
  m.add({-l / 2, 0.1f, -w / 2 + t}, {-l / 2 + t, h, w / 2 - t}, 1.0f);
  m.add({l / 2 - t, 0.1f, -w / 2 + t}, {l / 2, h, w / 2 - t}, 1.0f);
  m.add_round(-l / 2 + 0.15f, -w / 2 + 0.03f, 0.02f, 0.02f, h, h + 0.15f, 0.4f);
  return m;
}

Model make_shower(Rng& rng, float max_h) {
  Model m;
  m.category = category::kShower;
  const float s = rng.uniform(0.8f, 0.95f), h = std::min(max_h, rng.uniform(1.9f, 2.1f));
  m.add({-s / 2, 0, -s / 2}, {s / 2, 0.08f, s / 2}, 1.0f);                      // tray
  m.add({-s / 2, 0.08f, s / 2 - 0.01f}, {s / 2, h, s / 2}, 0.95f);             // glass front
  m.add({s / 2 - 0.01f, 0.08f, -s / 2}, {s / 2, h, s / 2 - 0.01f}, 0.95f);     // glass side
  m.add_round(0, -s / 2 + 0.02f, 0.015f, 0.015f, 1.0f, h - 0.05f, 0.4f);        // riser
  m.add({-0.1f, h - 0.1f, -s / 2 + 0.03f}, {0.1f, h - 0.07f, -s / 2 + 0.25f}, 0.5f);  // head
  return m;
}

Model make_towel(Rng& rng) {
  Model m;
  m.category = category::kTowel;
  const float w = rng.uniform(0.35f, 0.65f), h = rng.uniform(0.45f, 0.7f);
  m.add({-w / 2 - 0.05f, h - 0.03f, -0.01f}, {w / 2 + 0.05f, h, 0.04f}, 0.4f);  // rail
  m.add({-w / 2, 0, 0.0f}, {w / 2, h - 0.01f, 0.035f}, 1.0f);
  return m;
}

struct Counter {
  Model model;
  float height = 0, length = 0, depth = 0;
};

Counter make_counter(Rng& rng, float length) {
  Counter c;
  Model& m = c.model;
  m.category = category::kCounter;
  const float d = rng.uniform(0.58f, 0.65f), h = rng.uniform(0.88f, 0.94f);
  m.add({-length / 2 + 0.01f, 0, -d / 2}, {length / 2 - 0.01f, 0.1f, d / 2 - 0.06f}, 0.4f);
  m.add({-length / 2 + 0.01f, 0.1f, -d / 2}, {length / 2 - 0.01f, h - 0.04f, d / 2 - 0.02f}, 0.9f);
  m.add({-length / 2, h - 0.04f, -d / 2}, {length / 2, h, d / 2}, 1.0f);  // worktop
  const int doors = std::max(1, static_cast<int>(length / 0.6f));
  const float dw = (length - 0.02f) / static_cast<float>(doors);
  for (int i = 0; i < doors; ++i) {
    const float x0 = -length / 2 + 0.01f + dw * static_cast<float>(i);
    m.add({x0 + 0.005f, 0.12f, d / 2 - 0.02f}, {x0 + dw - 0.005f, h - 0.06f, d / 2 - 0.002f}, 0.8f);
  }
  c.height = h;
  c.length = length;
  c.depth = d;
  return c;
}

Model make_cooktop(Rng& rng) {
  Model m;
  m.category = category::kAppliances;
  const float w = rng.uniform(0.55f, 0.65f), d = 0.45f;
  m.add_c(0, 0, w / 2, d / 2, 0, 0.02f, 0.2f);
  for (float sx : {-1.0f, 1.0f})
    for (float sz : {-1.0f, 1.0f}) m.add_round(sx * w / 4, sz * d / 4, 0.08f, 0.08f, 0.02f, 0.03f, 0.05f);
  return m;
}

Model make_fridge(Rng& rng, float max_h) {
  Model m;
  m.category = category::kAppliances;
  const float w = rng.uniform(0.58f, 0.8f), d = rng.uniform(0.62f, 0.72f);
  const float h = std::min(max_h, rng.uniform(1.6f, 2.0f));
  m.add({-w / 2, 0, -d / 2}, {w / 2, h, d / 2 - 0.04f}, 1.0f);
  const float split = h * rng.uniform(0.55f, 0.7f);
  m.add({-w / 2 + 0.01f, 0.02f, d / 2 - 0.04f}, {w / 2 - 0.01f, split - 0.01f, d / 2 - 0.01f}, 0.95f);
  m.add({-w / 2 + 0.01f, split + 0.01f, d / 2 - 0.04f}, {w / 2 - 0.01f, h - 0.02f, d / 2 - 0.01f}, 0.95f);
  m.add({w / 2 - 0.08f, split - 0.4f, d / 2 - 0.01f}, {w / 2 - 0.05f, split + 0.3f, d / 2}, 0.3f);
  return m;
}

Model make_microwave(Rng& rng) {
  Model m;
  m.category = category::kAppliances;
  const float w = rng.uniform(0.45f, 0.55f), d = rng.uniform(0.32f, 0.4f), h = rng.uniform(0.26f, 0.32f);
  m.add({-w / 2, 0, -d / 2}, {w / 2, h, d / 2 - 0.01f}, 0.9f);
  m.add({-w / 2 + 0.03f, 0.03f, d / 2 - 0.01f}, {w / 2 - 0.15f, h - 0.03f, d / 2}, 0.1f);
  return m;
}

Model make_upper_cabinet(Rng& rng, float w, float h) {
  Model m;
  m.category = category::kCabinet;
  const float d = rng.uniform(0.3f, 0.36f);
  m.add({-w / 2, 0, -d / 2}, {w / 2, h, d / 2 - 0.015f}, 1.0f);
  const int doors = std::max(1, static_cast<int>(w / 0.5f));
  const float dw = w / static_cast<float>(doors);
  for (int i = 0; i < doors; ++i) {
    const float x0 = -w / 2 + dw * static_cast<float>(i);
    m.add({x0 + 0.005f, 0.01f, d / 2 - 0.015f}, {x0 + dw - 0.005f, h - 0.01f, d / 2}, 0.85f);
  }
  return m;
}

Model make_bowl(Rng& rng) {
  Model m;
  m.category = category::kObjects;
  const float r = rng.uniform(0.08f, 0.14f);
  m.add_round(0, 0, r * 0.6f, r * 0.6f, 0, 0.02f, 0.7f);
  m.add_round(0, 0, r, r, 0.02f, rng.uniform(0.06f, 0.1f), 1.0f);
  return m;
}

// A few jars, bottles or vases standing together in a w x d patch (one instance: a cluster).
Model make_clutter(Rng& rng, float w, float d, float max_h) {
  Model m;
  m.category = category::kObjects;
  const int n = rng.range(2, 4);
  const float slot = w / static_cast<float>(n);
  for (int i = 0; i < n; ++i) {
    const float r = std::min({slot / 2 - 0.005f, d / 2, rng.uniform(0.03f, 0.07f)});
    const float x = -w / 2 + slot * (static_cast<float>(i) + 0.5f);
    const float h = std::min(max_h, rng.uniform(0.08f, 0.3f));
    m.add_round(x, 0, r, r, 0, h, rng.uniform(0.5f, 1.0f));
    if (rng.chance(0.5f)) m.add_round(x, 0, r * 0.4f, r * 0.4f, h, std::min(max_h, h + 0.05f), 0.4f);
  }
  return m;
}

Model make_bench(Rng& rng) {
  Model m;
  m.category = category::kSeating;
  const float w = rng.uniform(0.8f, 1.3f), d = rng.uniform(0.32f, 0.42f), h = rng.uniform(0.42f, 0.48f);
  m.add({-w / 2, h - 0.05f, -d / 2}, {w / 2, h, d / 2}, 1.0f);
  m.add({-w / 2, 0, -d / 2}, {-w / 2 + 0.05f, h - 0.05f, d / 2}, 0.7f);
  m.add({w / 2 - 0.05f, 0, -d / 2}, {w / 2, h - 0.05f, d / 2}, 0.7f);
  m.add({-w / 2 + 0.05f, 0.1f, -d / 2 + 0.03f}, {w / 2 - 0.05f, 0.13f, d / 2 - 0.03f}, 0.8f);
  return m;
}

Model make_window(Rng& rng, float w, float h) {
  Model m;
  m.category = category::kWindow;
  const float f = rng.uniform(0.04f, 0.07f), d = 0.05f;
  m.add({-w / 2, 0, 0}, {-w / 2 + f, h, d}, 0.9f);
  m.add({w / 2 - f, 0, 0}, {w / 2, h, d}, 0.9f);
  m.add({-w / 2 + f, h - f, 0}, {w / 2 - f, h, d}, 0.9f);
  m.add({-w / 2 + f, 0, 0}, {w / 2 - f, f, d}, 0.9f);
  if (w > 1.0f) m.add({-f / 2, f, 0}, {f / 2, h - f, d}, 0.9f);  // mullion
  m.add({-w / 2 + f, f, 0.02f}, {w / 2 - f, h - f, 0.03f}, 0.3f);   // glass
  m.add({-w / 2 - 0.03f, -0.03f, 0}, {w / 2 + 0.03f, 0, rng.uniform(0.08f, 0.14f)}, 0.8f);  // sill
  return m;
}

Model make_curtain(Rng& rng, float h) {
  Model m;
  m.category = category::kCurtain;
  const float w = rng.uniform(0.2f, 0.4f);
  const int folds = rng.range(2, 4);
  const float fw = w / static_cast<float>(folds);
  for (int i = 0; i < folds; ++i) {
    const float x0 = -w / 2 + fw * static_cast<float>(i);
    const float z = i % 2 == 0 ? 0.06f : 0.08f;
    m.add({x0, 0, 0.03f}, {x0 + fw, h, z}, rng.uniform(0.8f, 1.0f));
  }
  return m;
}

Model make_ceiling_lamp(Rng& rng) {
  Model m;
  m.category = category::kLighting;
  const float r = rng.uniform(0.12f, 0.3f), h = rng.uniform(0.12f, 0.3f);
  m.add_round(0, 0, r, r, 0, h * 0.7f, 1.0f);
  m.add_round(0, 0, r * 0.6f, r * 0.6f, h * 0.7f, h, 0.8f);
  m.add_round(0, 0, 0.01f, 0.01f, h, h + 0.02f, 0.3f);
  return m;
}

// ---- Layout ------------------------------------------------------------------------------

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

std::vector<RoomKind> pick_kinds(Rng& rng, int n) {
  using K = RoomKind;
  switch (n) {
    case 1: {
      const K one[] = {K::kLivingRoom, K::kBedroom, K::kOffice, K::kKitchen};
      return {one[rng.range(0, 3)]};
    }
    case 2: return {K::kLivingRoom, rng.chance(0.5f) ? K::kBedroom : K::kKitchen};
    case 3: return {K::kLivingRoom, K::kBedroom, rng.chance(0.7f) ? K::kBathroom : K::kKitchen};
    default: break;
  }
  std::vector<K> kinds = {K::kLivingRoom, K::kKitchen, K::kBedroom, K::kBathroom};
  const K extra[] = {K::kBedroom, K::kOffice, K::kHallway};
  while (static_cast<int>(kinds.size()) < n) kinds.push_back(extra[rng.range(0, 2)]);
  return kinds;
}

// Shared wall between rooms a and b: the side of a it lies on and the shared interval.
struct Shared {
  int side_a = -1;
  float lo = 0, hi = 0;
};

Shared shared_wall(const Rect& a, const Rect& b) {
  Shared s;
  auto z_overlap = [&] { s.lo = std::max(a.z0, b.z0); s.hi = std::min(a.z1, b.z1); };
  auto x_overlap = [&] { s.lo = std::max(a.x0, b.x0); s.hi = std::min(a.x1, b.x1); };
  if (std::abs(a.x1 - b.x0) < kEps) { s.side_a = 1; z_overlap(); }
  else if (std::abs(a.x0 - b.x1) < kEps) { s.side_a = 3; z_overlap(); }
  else if (std::abs(a.z1 - b.z0) < kEps) { s.side_a = 2; x_overlap(); }
  else if (std::abs(a.z0 - b.z1) < kEps) { s.side_a = 0; x_overlap(); }
  if (s.hi <= s.lo) s.side_a = -1;
  return s;
}

Layout make_layout(Rng& rng, int n, const ApartmentConfig& c) {
  const float lo_side = c.min_room_size, hi_side = c.max_room_size;
  const float need = c.door_width + 2 * (c.wall_thickness / 2 + kDoorCornerMargin);
  for (int attempt = 0; attempt < 400; ++attempt) {
    Layout L;
    const float area = static_cast<float>(n) * rng.uniform(10.0f, 18.0f);
    const float aspect = rng.uniform(1.0f, 1.6f);
    float w = std::sqrt(area * aspect), d = area / w;
    if (rng.chance(0.5f)) std::swap(w, d);
    if (n == 1) {
      w = std::clamp(w, lo_side, hi_side);
      d = std::clamp(d, lo_side, hi_side);
    }
    // Tidy 5 cm numbers: walls on the same line then share exactly the same coordinate.
    w = std::round(w / 0.05f) * 0.05f;
    d = std::round(d / 0.05f) * 0.05f;
    L.outline = {0, 0, w, d};
    L.rooms = {L.outline};
    while (static_cast<int>(L.rooms.size()) < n) {
      int best = -1;
      for (int i = 0; i < static_cast<int>(L.rooms.size()); ++i) {
        const auto& r = L.rooms[i];
        if (std::max(r.w(), r.d()) < 2 * lo_side) continue;
        if (best < 0 || r.area() > L.rooms[best].area()) best = i;
      }
      if (best < 0) break;
      const Rect r = L.rooms[best];
      const bool along_x = r.w() >= r.d();
      const float len = along_x ? r.w() : r.d();
      float a = lo_side, b = len - lo_side;
      if (len - hi_side > a && len - hi_side < hi_side) a = len - hi_side;
      if (hi_side < b && hi_side > a) b = hi_side;
      const float t = std::round(rng.uniform(a, b) / 0.05f) * 0.05f;
      Rect p = r, q = r;
      if (along_x) { p.x1 = r.x0 + t; q.x0 = p.x1; }
      else { p.z1 = r.z0 + t; q.z0 = p.z1; }
      L.rooms[best] = p;
      L.rooms.push_back(q);
    }
    if (static_cast<int>(L.rooms.size()) != n) continue;
    bool sizes_ok = true;
    for (const auto& r : L.rooms)
      sizes_ok &= std::min(r.w(), r.d()) >= lo_side - kEps && std::max(r.w(), r.d()) <= hi_side + kEps;
    if (!sizes_ok) continue;

    // Kinds by shape: the bathroom is the smallest room, a hallway the most elongated one, the
    // living room the largest; the rest in random order.
    std::vector<RoomKind> wanted = pick_kinds(rng, n);
    std::vector<int> free_rooms(n);
    for (int i = 0; i < n; ++i) free_rooms[i] = i;
    L.kinds.assign(n, RoomKind::kBedroom);
    auto take = [&](auto better) {
      int best = 0;
      for (int i = 1; i < static_cast<int>(free_rooms.size()); ++i)
        if (better(L.rooms[free_rooms[i]], L.rooms[free_rooms[best]])) best = i;
      const int room = free_rooms[best];
      free_rooms.erase(free_rooms.begin() + best);
      return room;
    };
    auto elongation = [](const Rect& r) { return std::max(r.w(), r.d()) / std::min(r.w(), r.d()); };
    std::vector<RoomKind> rest;
    for (auto k : wanted) {
      if (k == RoomKind::kBathroom)
        L.kinds[take([](const Rect& a, const Rect& b) { return a.area() < b.area(); })] = k;
      else if (k == RoomKind::kHallway)
        L.kinds[take([&](const Rect& a, const Rect& b) { return elongation(a) > elongation(b); })] = k;
      else if (k == RoomKind::kLivingRoom)
        L.kinds[take([](const Rect& a, const Rect& b) { return a.area() > b.area(); })] = k;
      else
        rest.push_back(k);
    }
    for (auto k : rest) {
      const int pick = rng.range(0, static_cast<int>(free_rooms.size()) - 1);
      L.kinds[free_rooms[pick]] = k;
      free_rooms.erase(free_rooms.begin() + pick);
    }

    // Spanning tree (Prim) over walls long enough for a doorway. Hallways and living rooms are
    // preferred as hubs, bathrooms stay leaves where they can.
    int root = 0;
    for (int i = 0; i < n; ++i)
      if (L.kinds[i] == RoomKind::kHallway || (L.kinds[i] == RoomKind::kLivingRoom &&
                                               L.kinds[root] != RoomKind::kHallway))
        root = i;
    std::vector<bool> in_tree(n, false);
    in_tree[root] = true;
    L.doors.assign(n, {});
    bool connected = true;
    for (int added = 1; added < n; ++added) {
      struct Edge { int a, b; Shared s; float weight; };
      std::vector<Edge> edges;
      float total = 0;
      for (int a = 0; a < n; ++a) {
        if (!in_tree[a]) continue;
        for (int b = 0; b < n; ++b) {
          if (in_tree[b]) continue;
          const Shared s = shared_wall(L.rooms[a], L.rooms[b]);
          if (s.side_a < 0 || s.hi - s.lo < need) continue;
          float weight = s.hi - s.lo;
          if (L.kinds[a] == RoomKind::kHallway || L.kinds[a] == RoomKind::kLivingRoom) weight *= 3;
          if (L.kinds[a] == RoomKind::kBathroom) weight *= 0.1f;
          edges.push_back({a, b, s, weight});
          total += weight;
        }
      }
      if (edges.empty()) { connected = false; break; }
      float pick = rng.uniform() * total;
      std::size_t e = 0;
      while (e + 1 < edges.size() && pick >= edges[e].weight) pick -= edges[e++].weight;
      const Edge& edge = edges[e];
      const float margin = c.wall_thickness / 2 + kDoorCornerMargin + c.door_width / 2;
      const float centre = rng.uniform(edge.s.lo + margin, edge.s.hi - margin);
      const float dlo = centre - c.door_width / 2, dhi = centre + c.door_width / 2;
      L.doors[edge.a].push_back({edge.s.side_a, dlo, dhi});
      L.doors[edge.b].push_back({(edge.s.side_a + 2) % 4, dlo, dhi});
      in_tree[edge.b] = true;
    }
    if (connected) return L;
  }
  throw Error("generate_apartment: could not lay out " + std::to_string(n) +
              " rooms with sides in [" + std::to_string(c.min_room_size) + ", " +
              std::to_string(c.max_room_size) + "] m and " + std::to_string(c.door_width) +
              " m doorways; widen min_room_size..max_room_size or narrow door_width");
}

// ---- Furnishing --------------------------------------------------------------------------

struct Placed {
  Aabb box;
  Aabb local;
  Vector2f origin;
  int quarter = 0;
  float base_y = 0;
  int support = -1;
  int side = -1;  // wall it stands against, -1 if none
};

class Furnisher {
 public:
  Furnisher(Scene& scene, Rng& rng, const ApartmentConfig& config, int room, const Rect& inner,
            const std::vector<Door>& doors, std::array<bool, 4> outer)
      : scene_(scene), rng_(rng), config_(config), room_(room), inner_(inner), doors_(doors),
        outer_(outer) {
    for (const auto& d : doors_) {
      Aabb zone;
      zone.min.y() = 0;
      zone.max.y() = config_.wall_height;
      const float lo = d.lo - kDoorClearSide, hi = d.hi + kDoorClearSide;
      switch (d.side) {
        case 0: zone.min.x() = lo; zone.max.x() = hi; zone.min.z() = inner_.z0; zone.max.z() = inner_.z0 + kDoorClearDepth; break;
        case 2: zone.min.x() = lo; zone.max.x() = hi; zone.min.z() = inner_.z1 - kDoorClearDepth; zone.max.z() = inner_.z1; break;
        case 1: zone.min.z() = lo; zone.max.z() = hi; zone.min.x() = inner_.x1 - kDoorClearDepth; zone.max.x() = inner_.x1; break;
        default: zone.min.z() = lo; zone.max.z() = hi; zone.min.x() = inner_.x0; zone.max.x() = inner_.x0 + kDoorClearDepth; break;
      }
      blocked_.push_back(zone);
    }
    nx_ = std::max(1, static_cast<int>(std::ceil(inner_.w() / kGridCell)));
    nz_ = std::max(1, static_cast<int>(std::ceil(inner_.d() / kGridCell)));
  }

  Rng& rng() { return rng_; }
  const Rect& inner() const { return inner_; }
  const Placed& placed(int i) const { return placed_[i]; }
  float side_length(int side) const { return side % 2 == 0 ? inner_.w() : inner_.d(); }
  bool outer(int side) const { return outer_[side]; }
  const ApartmentConfig& config() const { return config_; }

  // The one gate every object goes through (see the file comment).
  int place(const Model& model, Vector2f origin, int quarter, float base_y, int support = -1,
            int side = -1) {
    if (model.parts.empty()) return -1;
    Placed p;
    p.local = model.bounds();
    p.origin = origin;
    p.quarter = quarter & 3;
    p.base_y = base_y;
    p.support = support;
    p.side = side;
    p.box = world_box(p, p.local);
    if (p.box.min.x() < inner_.x0 - kEps || p.box.max.x() > inner_.x1 + kEps ||
        p.box.min.z() < inner_.z0 - kEps || p.box.max.z() > inner_.z1 + kEps ||
        p.box.max.y() > config_.wall_height - 0.02f)
      return -1;
    for (const auto& z : blocked_)
      if (overlaps(z, p.box)) return -1;
    for (int i = 0; i < static_cast<int>(placed_.size()); ++i)
      if (i != support && overlaps(placed_[i].box, p.box)) return -1;
    if (in_slab(p.box) && !walkable(&p.box)) return -1;

    const auto& name = category_info(model.category).name;
    const int count = per_category_[model.category]++;
    Instance inst;
    inst.name = scene_.rooms[room_].name + "/" + std::string(name) + "_" + std::to_string(count);
    inst.category = model.category;
    inst.room = room_;
    inst.material = random_material(rng_);
    const int id = scene_.add_instance(std::move(inst));
    for (const auto& part : model.parts) {
      const Aabb b = world_box(p, {part.lo, part.hi});
      if (part.round)
        add_prism(scene_, id, b.min, b.max, Vector3f::Constant(part.shade));
      else
        scene_.add_box(id, (b.min + b.max) * 0.5f, (b.max - b.min) * 0.5f, 0.0f,
                       Vector3f::Constant(part.shade));
    }
    placed_.push_back(p);
    return static_cast<int>(placed_.size()) - 1;
  }

  // Back against side `side`, centred at `u` along it.
  int at_wall(const Model& model, int side, float u, float base_y = 0, float gap = 0.01f) {
    const Aabb b = model.bounds();
    return place(model, wall_point(side, u) + front_dir(side) * (gap - b.min.z()), side, base_y,
                 -1, side);
  }

  int any_wall(const Model& model, int tries = 40, float base_y = 0, int only_side = -1) {
    const Aabb b = model.bounds();
    const float half = std::max(-b.min.x(), b.max.x());
    for (int t = 0; t < tries; ++t) {
      const int side = only_side >= 0 ? only_side : rng_.range(0, 3);
      const float lo = side_lo(side) + half, hi = side_hi(side) - half;
      if (hi < lo) continue;
      // Half of the tries hug a corner: furniture in real rooms does.
      float u = rng_.uniform(lo, hi);
      if (rng_.chance(0.3f)) u = rng_.chance(0.5f) ? lo : hi;
      const int i = at_wall(model, side, u, base_y);
      if (i >= 0) return i;
    }
    return -1;
  }

  // Next to `anchor` along the same wall (sign = +1 / -1 along the anchor's right).
  int beside(int anchor, const Model& model, float sign, float gap, float base_y = 0) {
    const Placed& a = placed_[anchor];
    if (a.side < 0) return -1;
    const Aabb b = model.bounds();
    const float a_ext = sign > 0 ? a.local.max.x() : -a.local.min.x();
    const float m_ext = sign > 0 ? -b.min.x() : b.max.x();
    const Vector2f p = a.origin + right_dir(a.quarter) * (sign * (a_ext + gap + m_ext));
    return at_wall(model, a.side, a.side % 2 == 0 ? p.x() : p.y(), base_y);
  }

  // Facing `anchor` from its side `dir` (0 front, 1 right, 2 back, 3 left), shifted by `shift`.
  int facing(int anchor, const Model& model, int dir, float gap, float shift = 0) {
    const Placed& a = placed_[anchor];
    const Vector2f d = rotate(a.quarter, rotate(3 * dir, {0, 1}));
    const float ext = dir == 0 ? a.local.max.z() : dir == 1 ? a.local.max.x()
                    : dir == 2 ? -a.local.min.z() : -a.local.min.x();
    const Aabb b = model.bounds();
    const Vector2f perp(-d.y(), d.x());
    return place(model, a.origin + d * (ext + gap + b.max.z()) + perp * shift,
                 quarter_facing(-d), 0);
  }

  // In front of `anchor`, turned like it (a coffee table before a sofa).
  int in_front(int anchor, const Model& model, float gap) {
    const Placed& a = placed_[anchor];
    const Aabb b = model.bounds();
    return place(model, a.origin + front_dir(a.quarter) * (a.local.max.z() + gap - b.min.z()),
                 a.quarter, 0);
  }

  // On `support`, at `local` in the support's frame, standing at height `y` above its base.
  int on(int support, const Model& model, Vector2f local, float y) {
    if (support < 0) return -1;
    const Placed& s = placed_[support];
    return place(model, s.origin + rotate(s.quarter, local), s.quarter, s.base_y + y, support);
  }

  // On the wall above (or level with) `anchor`, e.g. a picture over a bed.
  int on_wall_above(int anchor, const Model& model, float y) {
    const Placed& a = placed_[anchor];
    if (a.side < 0) return -1;
    const float u = a.side % 2 == 0 ? a.origin.x() : a.origin.y();
    return at_wall(model, a.side, u, y, 0.0f);
  }

  int free_spot(const Model& model, int tries, float margin) {
    const Aabb b = model.bounds();
    for (int t = 0; t < tries; ++t) {
      const int q = rng_.range(0, 1);
      const float hx = q == 0 ? b.max.x() : b.max.z(), hz = q == 0 ? b.max.z() : b.max.x();
      const float x0 = inner_.x0 + margin + hx, x1 = inner_.x1 - margin - hx;
      const float z0 = inner_.z0 + margin + hz, z1 = inner_.z1 - margin - hz;
      if (x1 < x0 || z1 < z0) continue;
      const int i = place(model, {rng_.uniform(x0, x1), rng_.uniform(z0, z1)}, q, 0);
      if (i >= 0) return i;
    }
    return -1;
  }

 private:
  float side_lo(int side) const { return side % 2 == 0 ? inner_.x0 : inner_.z0; }
  float side_hi(int side) const { return side % 2 == 0 ? inner_.x1 : inner_.z1; }
  Vector2f wall_point(int side, float u) const {
    switch (side) {
      case 0: return {u, inner_.z0};
      case 1: return {inner_.x1, u};
      case 2: return {u, inner_.z1};
      default: return {inner_.x0, u};
    }
  }

  static Aabb world_box(const Placed& p, const Aabb& local) {
    const Vector2f a = p.origin + rotate(p.quarter, {local.min.x(), local.min.z()});
    const Vector2f b = p.origin + rotate(p.quarter, {local.max.x(), local.max.z()});
    Aabb w;
    w.min = {std::min(a.x(), b.x()), p.base_y + local.min.y(), std::min(a.y(), b.y())};
    w.max = {std::max(a.x(), b.x()), p.base_y + local.max.y(), std::max(a.y(), b.y())};
    return w;
  }

  // Free floor for the agent: inside the room, away from walls except in doorways, away from
  // every obstacle in the agent's height slab. Doorways and most of the free floor must form one
  // connected region.
  bool walkable(const Aabb* extra) const {
    std::vector<std::uint8_t> free(static_cast<std::size_t>(nx_) * nz_, 1);
    auto cx = [&](int i) { return inner_.x0 + (static_cast<float>(i) + 0.5f) * kGridCell; };
    auto cz = [&](int k) { return inner_.z0 + (static_cast<float>(k) + 0.5f) * kGridCell; };
    auto in_door = [&](int side, float u) {
      for (const auto& d : doors_)
        if (d.side == side && u > d.lo + kAgentRadius && u < d.hi - kAgentRadius) return true;
      return false;
    };
    for (int k = 0; k < nz_; ++k)
      for (int i = 0; i < nx_; ++i) {
        const float x = cx(i), z = cz(k);
        bool blocked = (z - inner_.z0 < kAgentRadius && !in_door(0, x)) ||
                       (inner_.x1 - x < kAgentRadius && !in_door(1, z)) ||
                       (inner_.z1 - z < kAgentRadius && !in_door(2, x)) ||
                       (x - inner_.x0 < kAgentRadius && !in_door(3, z)) || x > inner_.x1 ||
                       z > inner_.z1;
        if (blocked) free[static_cast<std::size_t>(k) * nx_ + i] = 0;
      }
    auto rasterise = [&](const Aabb& b) {
      if (!in_slab(b)) return;
      const int i0 = std::max(0, static_cast<int>(std::floor((b.min.x() - kAgentRadius - inner_.x0) / kGridCell)));
      const int i1 = std::min(nx_ - 1, static_cast<int>(std::floor((b.max.x() + kAgentRadius - inner_.x0) / kGridCell)));
      const int k0 = std::max(0, static_cast<int>(std::floor((b.min.z() - kAgentRadius - inner_.z0) / kGridCell)));
      const int k1 = std::min(nz_ - 1, static_cast<int>(std::floor((b.max.z() + kAgentRadius - inner_.z0) / kGridCell)));
      for (int k = k0; k <= k1; ++k)
        for (int i = i0; i <= i1; ++i) {
          const float x = cx(i), z = cz(k);
          if (x > b.min.x() - kAgentRadius && x < b.max.x() + kAgentRadius &&
              z > b.min.z() - kAgentRadius && z < b.max.z() + kAgentRadius)
            free[static_cast<std::size_t>(k) * nx_ + i] = 0;
        }
    };
    for (const auto& p : placed_) rasterise(p.box);
    if (extra) rasterise(*extra);

    std::vector<int> label(free.size(), -1);
    std::vector<int> sizes;
    std::vector<int> stack;
    int total = 0;
    for (std::size_t c = 0; c < free.size(); ++c) {
      if (!free[c]) continue;
      ++total;
      if (label[c] >= 0) continue;
      const int id = static_cast<int>(sizes.size());
      sizes.push_back(0);
      stack.assign(1, static_cast<int>(c));
      label[c] = id;
      while (!stack.empty()) {
        const int cell = stack.back();
        stack.pop_back();
        ++sizes[id];
        const int i = cell % nx_, k = cell / nx_;
        const int nb[4][2] = {{i - 1, k}, {i + 1, k}, {i, k - 1}, {i, k + 1}};
        for (const auto& n : nb) {
          if (n[0] < 0 || n[0] >= nx_ || n[1] < 0 || n[1] >= nz_) continue;
          const int nc = n[1] * nx_ + n[0];
          if (free[nc] && label[nc] < 0) { label[nc] = id; stack.push_back(nc); }
        }
      }
    }
    if (total == 0) return false;
    int main = -1;
    for (const auto& d : doors_) {
      const float u = (d.lo + d.hi) / 2;
      int i = 0, k = 0;
      // A point just inside the doorway, in the opening the wall inflation leaves free.
      constexpr float kIn = 0.08f;
      switch (d.side) {
        case 0: i = cell_x(u); k = cell_z(inner_.z0 + kIn); break;
        case 2: i = cell_x(u); k = cell_z(inner_.z1 - kIn); break;
        case 1: k = cell_z(u); i = cell_x(inner_.x1 - kIn); break;
        default: k = cell_z(u); i = cell_x(inner_.x0 + kIn); break;
      }
      const int l = label[static_cast<std::size_t>(k) * nx_ + i];
      if (l < 0 || (main >= 0 && l != main)) return false;
      main = l;
    }
    if (main < 0) main = static_cast<int>(std::max_element(sizes.begin(), sizes.end()) - sizes.begin());
    return static_cast<float>(sizes[main]) >= kMinConnectedFloor * static_cast<float>(total);
  }
  int cell_x(float x) const { return std::clamp(static_cast<int>((x - inner_.x0) / kGridCell), 0, nx_ - 1); }
  int cell_z(float z) const { return std::clamp(static_cast<int>((z - inner_.z0) / kGridCell), 0, nz_ - 1); }

  Scene& scene_;
  Rng& rng_;
  const ApartmentConfig& config_;
  int room_;
  Rect inner_;
  std::vector<Door> doors_;
  std::array<bool, 4> outer_;
  std::vector<Aabb> blocked_;
  std::vector<Placed> placed_;
  std::array<int, kCategoryCount> per_category_{};
  int nx_ = 1, nz_ = 1;
};

// A plant in a free spot by a wall; big rooms sometimes get two.
void add_plants(Furnisher& f, int count) {
  for (int i = 0; i < count; ++i) f.any_wall(make_plant(f.rng(), false), 30);
}

void add_shelving(Furnisher& f, const ApartmentConfig& c, bool narrow) {
  const Shelf shelf = make_shelving(f.rng(), c.wall_height - 0.3f, narrow);
  const int s = f.any_wall(shelf.model, 40);
  if (s >= 0 && c.small_objects) {
    f.on(s, make_books(f.rng(), shelf), {0, 0}, 0);
    const float top = shelf.model.height();
    if (f.rng().chance(0.6f))
      f.on(s, make_clutter(f.rng(), shelf.inner_w * 0.5f, shelf.depth * 0.6f, c.wall_height - 0.1f - top),
           {f.rng().uniform(-0.2f, 0.2f) * shelf.inner_w, 0}, top);
  }
}

void add_picture(Furnisher& f, float min_y) {
  Rng& rng = f.rng();
  const Model pic = make_picture(rng);
  f.any_wall(pic, 30, std::max(min_y, rng.uniform(1.2f, 1.6f)));
}

// Windows on the apartment's outer walls, after the furniture so that they fit around it (low
// furniture may stand under a window, a wardrobe may not), with curtains sometimes; a ceiling lamp.
void add_windows_and_lights(Furnisher& f) {
  Rng& rng = f.rng();
  const auto& c = f.config();
  for (int side = 0; side < 4; ++side) {
    if (!f.outer(side) || !rng.chance(0.8f)) continue;
    const float w = std::min(rng.uniform(0.7f, 1.8f), f.side_length(side) - 0.9f);
    const float sill = rng.uniform(0.8f, 1.0f);
    const float h = std::min(c.door_height, c.wall_height - 0.35f) - sill;
    if (w < 0.5f || h < 0.6f) continue;
    const int win = f.any_wall(make_window(rng, w, h), 20, sill, side);
    if (win >= 0 && rng.chance(0.5f)) {
      const float ch = std::min(c.wall_height - 0.15f, sill + h + 0.1f) - 0.3f;
      const Model curtain = make_curtain(rng, ch);
      f.beside(win, curtain, 1.0f, 0.01f, 0.3f);
      f.beside(win, curtain, -1.0f, 0.01f, 0.3f);
    }
  }
  const Model lamp = make_ceiling_lamp(rng);
  f.place(lamp, {(f.inner().x0 + f.inner().x1) / 2, (f.inner().z0 + f.inner().z1) / 2}, 0,
          c.wall_height - 0.03f - lamp.height());
}

void furnish_bedroom(Furnisher& f, const ApartmentConfig& c) {
  Rng& rng = f.rng();
  const float small_side = std::min(f.inner().w(), f.inner().d());
  Bed bed = make_bed(rng, small_side > 2.8f);
  int b = f.any_wall(bed.model, 60);
  if (b < 0) { bed = make_bed(rng, false); b = f.any_wall(bed.model, 60); }
  if (b >= 0) {
    if (c.small_objects) {
      const int pillows = bed.width > 1.3f ? 2 : 1;
      const float pw = bed.width / static_cast<float>(pillows) - 0.08f;
      for (int i = 0; i < pillows; ++i) {
        const float x = -bed.width / 2 + bed.width / static_cast<float>(pillows) * (static_cast<float>(i) + 0.5f);
        f.on(b, make_pillow(rng, pw), {x, -bed.length / 2 + 0.3f}, bed.top);
      }
    }
    const float nw = rng.uniform(0.4f, 0.55f), nd = rng.uniform(0.35f, 0.45f), nh = rng.uniform(0.45f, 0.6f);
    const int stands = rng.chance(0.7f) ? 2 : 1;
    for (int i = 0; i < stands; ++i) {
      const float sign = (i == 0) == rng.chance(0.5f) ? 1.0f : -1.0f;
      const int n = f.beside(b, make_drawers(nw, nd, nh, 2), sign, 0.05f);
      if (n >= 0 && c.small_objects && rng.chance(0.8f)) f.on(n, make_lamp(rng, false), {0, 0}, nh);
    }
    f.on_wall_above(b, make_picture(rng), bed.headboard + rng.uniform(0.15f, 0.3f));
  }
  f.any_wall(make_wardrobe(rng, c.wall_height - 0.2f), 50);
  if (rng.chance(0.5f)) f.any_wall(make_drawers(vary(rng, 0.9f), vary(rng, 0.45f), vary(rng, 0.85f), 3), 30);
  if (rng.chance(0.5f)) add_plants(f, 1);
  if (rng.chance(0.4f)) f.any_wall(make_chair(rng), 30);
  if (rng.chance(0.4f)) add_picture(f, 1.2f);
}

void furnish_bathroom(Furnisher& f, const ApartmentConfig& c) {
  Rng& rng = f.rng();
  f.any_wall(make_toilet(rng), 60);
  // A vanity (cabinet + basin) or a pedestal sink with a cabinet elsewhere.
  int sink = -1;
  float sink_top = 0;
  if (rng.chance(0.6f)) {
    const float w = rng.uniform(0.6f, 1.0f), d = rng.uniform(0.45f, 0.55f), h = rng.uniform(0.78f, 0.86f);
    const int v = f.any_wall(make_low_cabinet(rng, w, d, h), 50);
    if (v >= 0) {
      f.on(v, make_basin(rng, w - 0.1f, d - 0.05f), {0, 0}, h);
      if (c.small_objects && w > 0.8f)
        f.on(v, make_clutter(rng, 0.15f, 0.12f, 0.25f), {w / 2 - 0.1f, -d / 2 + 0.1f}, h);
      sink = v;
      sink_top = h;
    }
  }
  if (sink < 0) {
    const Model ps = make_pedestal_sink(rng);
    sink = f.any_wall(ps, 60);
    sink_top = ps.height();
    f.any_wall(make_upper_cabinet(rng, rng.uniform(0.4f, 0.6f), rng.uniform(0.5f, 0.7f)), 30,
               rng.uniform(1.55f, 1.7f));
  }
  if (sink >= 0)
    f.on_wall_above(sink, make_mirror(rng, rng.uniform(0.45f, 0.7f)), std::max(1.15f, sink_top + 0.3f));
  const bool tub_first = rng.chance(0.6f);
  for (int pass = 0; pass < 2; ++pass) {
    const bool tub = (pass == 0) == tub_first;
    const int i = tub ? f.any_wall(make_bathtub(rng), 60) : f.any_wall(make_shower(rng, c.wall_height - 0.3f), 60);
    if (i >= 0) break;
  }
  if (c.small_objects) f.any_wall(make_towel(rng), 40, rng.uniform(0.9f, 1.1f));
  if (rng.chance(0.3f)) add_plants(f, 1);
}

void furnish_living_room(Furnisher& f, const ApartmentConfig& c) {
  Rng& rng = f.rng();
  const float longest = std::max(f.inner().w(), f.inner().d());
  Sofa sofa = make_sofa(rng, longest - 1.2f);
  int s = f.any_wall(sofa.model, 60);
  if (s < 0) { sofa = make_sofa(rng, 1.6f); s = f.any_wall(sofa.model, 60); }
  int table = -1;
  if (s >= 0) {
    if (c.small_objects) {
      const int cushions = rng.range(1, 3);
      const float cw = sofa.inner_w / 3.0f;
      for (int i = 0; i < cushions; ++i) {
        Model cushion;
        cushion.category = category::kCushion;
        const float w = std::min(cw - 0.04f, rng.uniform(0.35f, 0.48f));
        cushion.add_c(0, 0, w / 2, 0.07f, 0, rng.uniform(0.3f, 0.42f));
        const float x = -sofa.inner_w / 2 + cw * (static_cast<float>(i) + 0.5f);
        f.on(s, cushion, {x, sofa.seat_z0 + 0.09f}, sofa.seat);
      }
    }
    const float tw = std::min(1.2f, sofa.inner_w * rng.uniform(0.5f, 0.8f));
    table = f.in_front(s, make_table(tw, rng.uniform(0.5f, 0.7f), rng.uniform(0.38f, 0.46f), true),
                       rng.uniform(0.35f, 0.45f));
    if (table >= 0 && c.small_objects && rng.chance(0.6f))
      f.on(table, rng.chance(0.5f) ? make_bowl(rng) : make_clutter(rng, 0.3f, 0.15f, 0.3f), {0, 0},
           f.placed(table).local.max.y());
    add_picture(f, 1.25f);
  }
  // TV stand opposite the sofa when that wall is free, else any wall.
  const float sw = rng.uniform(1.0f, 1.8f), sd = rng.uniform(0.38f, 0.45f), sh = rng.uniform(0.4f, 0.55f);
  const Model stand = make_low_cabinet(rng, sw, sd, sh);
  int tv_stand = -1;
  if (s >= 0) {
    const Placed& p = f.placed(s);
    const int side = (p.side + 2) % 4;
    const float u = p.side % 2 == 0 ? p.origin.x() : p.origin.y();
    tv_stand = f.at_wall(stand, side, u);
  }
  if (tv_stand < 0) tv_stand = f.any_wall(stand, 50);
  if (tv_stand >= 0) f.on(tv_stand, make_tv(rng, sw - 0.1f), {0, 0}, sh);
  // Armchairs beside the coffee table, facing it; else by a wall.
  const int chairs = rng.range(1, 2);
  for (int i = 0; i < chairs; ++i) {
    const Model chair = make_armchair(rng);
    int a = table >= 0 ? f.facing(table, chair, i == 0 ? 1 : 3, rng.uniform(0.25f, 0.4f)) : -1;
    if (a < 0) a = f.any_wall(chair, 40);
  }
  add_plants(f, rng.range(1, 2));
  add_shelving(f, c, false);
  if (rng.chance(0.5f)) f.any_wall(make_lamp(rng, true), 30);
}

void furnish_kitchen(Furnisher& f, const ApartmentConfig& c) {
  Rng& rng = f.rng();
  int counter = -1;
  Counter ct;
  // Shorter and shorter runs until one fits between the doorways.
  for (int attempt = 0; attempt < 12 && counter < 0; ++attempt) {
    const int side = rng.range(0, 3);
    const float len = std::min(f.side_length(side) - 0.2f,
                               rng.uniform(1.6f, 3.0f) * (1.0f - 0.06f * static_cast<float>(attempt)));
    if (len < 1.0f) continue;
    ct = make_counter(rng, std::round(len / 0.05f) * 0.05f);
    counter = f.any_wall(ct.model, 30, 0, side);
  }
  if (counter >= 0) {
    // Sink and cooktop on the worktop, at separate ends; upper cabinets on the wall above.
    const float half = ct.length / 2;
    const float sign = rng.chance(0.5f) ? 1.0f : -1.0f;
    f.on(counter, make_basin(rng, 0.6f, ct.depth - 0.1f), {sign * (half - 0.4f), 0}, ct.height);
    if (ct.length >= 1.6f) f.on(counter, make_cooktop(rng), {-sign * (half - 0.4f), 0}, ct.height);
    if (c.small_objects && ct.length >= 2.2f && rng.chance(0.6f))
      f.on(counter, make_microwave(rng), {0, -0.05f}, ct.height);
    if (c.small_objects)
      for (int i = 0; i < 4; ++i)
        f.on(counter, make_clutter(rng, 0.35f, 0.25f, 0.35f), {rng.uniform(-half + 0.2f, half - 0.2f), -0.1f}, ct.height);
    const float top = std::min(c.wall_height - 0.1f, 2.3f);
    const float bottom = 1.55f;
    if (top - bottom > 0.4f)
      f.on_wall_above(counter, make_upper_cabinet(rng, ct.length * rng.uniform(0.6f, 1.0f), top - bottom), bottom);
  }
  const Model fridge = make_fridge(rng, c.wall_height - 0.2f);
  int fr = counter >= 0 ? f.beside(counter, fridge, rng.chance(0.5f) ? 1.0f : -1.0f, 0.02f) : -1;
  if (fr < 0) fr = f.any_wall(fridge, 50);
  // Dining table with chairs around it.
  const float tw = rng.uniform(0.9f, 1.6f), td = rng.uniform(0.7f, 0.9f);
  int table = f.free_spot(make_table(tw, td, rng.uniform(0.72f, 0.77f), false), 40, 0.55f);
  if (table < 0) table = f.any_wall(make_table(tw * 0.8f, td, 0.75f, false), 40);
  if (table >= 0) {
    const int chairs = rng.range(2, 4);
    int placed = 0;
    const int order[4] = {0, 2, 1, 3};
    for (int i = 0; i < 4 && placed < chairs; ++i) {
      const Model chair = make_chair(rng);
      const float shift = order[i] % 2 == 0 && tw > 1.3f ? rng.uniform(-0.2f, 0.2f) : 0.0f;
      if (f.facing(table, chair, order[i], 0.05f, shift) >= 0) ++placed;
    }
    if (c.small_objects && rng.chance(0.6f)) {
      if (rng.chance(0.5f)) f.on(table, make_bowl(rng), {0, 0}, f.placed(table).local.max.y());
      else f.on(table, make_plant(rng, true), {0, 0}, f.placed(table).local.max.y());
    }
  }
  if (rng.chance(0.4f)) f.any_wall(make_low_cabinet(rng, vary(rng, 0.9f), vary(rng, 0.45f), vary(rng, 0.85f)), 30);
  if (rng.chance(0.4f)) add_plants(f, 1);
}

void furnish_office(Furnisher& f, const ApartmentConfig& c) {
  Rng& rng = f.rng();
  const float dw = rng.uniform(1.0f, 1.6f), dd = rng.uniform(0.6f, 0.75f), dh = rng.uniform(0.72f, 0.76f);
  const int desk = f.any_wall(make_table(dw, dd, dh, false), 60);
  if (desk >= 0) {
    const Model chair = make_office_chair(rng);
    if (f.facing(desk, chair, 0, 0.05f) < 0) f.any_wall(chair, 40);
    f.on(desk, make_monitor(rng), {rng.uniform(-0.15f, 0.15f), -dd / 2 + 0.15f}, dh);
    if (c.small_objects && rng.chance(0.6f)) f.on(desk, make_lamp(rng, false), {dw / 2 - 0.15f, -dd / 2 + 0.15f}, dh);
    if (c.small_objects && rng.chance(0.4f)) f.on(desk, make_plant(rng, true), {-dw / 2 + 0.15f, -dd / 2 + 0.15f}, dh);
  } else {
    f.any_wall(make_office_chair(rng), 30);
  }
  add_shelving(f, c, false);
  if (rng.chance(0.5f)) add_shelving(f, c, false);
  add_plants(f, 1);
  if (rng.chance(0.5f)) f.any_wall(make_low_cabinet(rng, vary(rng, 0.5f), vary(rng, 0.5f), vary(rng, 0.7f)), 30);
  if (rng.chance(0.5f)) add_picture(f, 1.2f);
}

void furnish_hallway(Furnisher& f, const ApartmentConfig& c) {
  Rng& rng = f.rng();
  if (rng.chance(0.7f)) add_plants(f, 1);
  if (rng.chance(0.7f)) add_picture(f, 1.3f);
  if (rng.chance(0.5f)) add_shelving(f, c, true);
  if (rng.chance(0.5f)) f.any_wall(make_bench(rng), 30);
}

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

}  // namespace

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
    Furnisher f(scene, rng, c, r, inner, layout.doors[r], outer);
    switch (layout.kinds[r]) {
      case RoomKind::kBedroom: furnish_bedroom(f, c); break;
      case RoomKind::kBathroom: furnish_bathroom(f, c); break;
      case RoomKind::kLivingRoom: furnish_living_room(f, c); break;
      case RoomKind::kKitchen: furnish_kitchen(f, c); break;
      case RoomKind::kOffice: furnish_office(f, c); break;
      case RoomKind::kHallway: furnish_hallway(f, c); break;
    }
    add_windows_and_lights(f);
  }
  return scene;
}

// ---- Statistics --------------------------------------------------------------------------

namespace {
bool is_structure(CategoryId c) {
  return c == category::kWall || c == category::kFloor || c == category::kCeiling ||
         c == category::kDoor || c == category::kVoid || c == category::kUnlabeled;
}
}  // namespace

void LayoutStatistics::add(const Scene& scene) {
  ++scenes;
  std::vector<std::array<int, kCategoryCount>> counts(scene.rooms.size());
  for (auto& c : counts) c.fill(0);
  for (const auto& inst : scene.instances)
    if (inst.room >= 0 && inst.room < static_cast<int>(scene.rooms.size()) && inst.category < kCategoryCount)
      ++counts[inst.room][inst.category];
  for (std::size_t r = 0; r < scene.rooms.size(); ++r) {
    const int kind = static_cast<int>(scene.rooms[r].kind);
    if (kind < 0 || kind >= kRoomKindCount) continue;
    ++rooms[kind];
    for (int a = 0; a < kCategoryCount; ++a) {
      if (counts[r][a] == 0) continue;
      instances[kind][a] += counts[r][a];
      ++rooms_with[kind][a];
      if (is_structure(static_cast<CategoryId>(a))) continue;
      for (int b = 0; b < kCategoryCount; ++b)
        if (counts[r][b] > 0 && !is_structure(static_cast<CategoryId>(b))) ++co_occurrence[a][b];
    }
  }
}

nlohmann::json LayoutStatistics::to_json() const {
  nlohmann::json j;
  j["scenes"] = scenes;
  nlohmann::json kinds = nlohmann::json::object();
  for (int k = 0; k < kRoomKindCount; ++k) {
    nlohmann::json kj;
    kj["rooms"] = rooms[k];
    nlohmann::json inst = nlohmann::json::object(), with = nlohmann::json::object();
    for (int c = 0; c < kCategoryCount; ++c) {
      const std::string name(category_info(static_cast<CategoryId>(c)).name);
      if (instances[k][c]) inst[name] = instances[k][c];
      if (rooms_with[k][c]) with[name] = rooms_with[k][c];
    }
    kj["instances"] = inst;
    kj["rooms_with"] = with;
    kinds[room_kind_name(static_cast<RoomKind>(k))] = kj;
  }
  j["room_kinds"] = kinds;
  nlohmann::json co = nlohmann::json::object();
  for (int a = 0; a < kCategoryCount; ++a) {
    nlohmann::json row = nlohmann::json::object();
    for (int b = 0; b < kCategoryCount; ++b)
      if (co_occurrence[a][b]) row[std::string(category_info(static_cast<CategoryId>(b)).name)] = co_occurrence[a][b];
    if (!row.empty()) co[std::string(category_info(static_cast<CategoryId>(a)).name)] = row;
  }
  j["co_occurrence"] = co;
  return j;
}

}  // namespace segnav::sim
