// Builds the navigability grid by conservative rasterisation of a Scene's triangles.
//
// Three passes over the triangles' 2D footprints (each triangle is clipped to every cell its
// projection overlaps, so the height range is the one of the part above that cell):
//   1. floor: the highest upward-facing surface within floor_height ± max_climb;
//   2. body:  anything between floor + max_climb and floor + height blocks the cell, and so does
//             the underside of a solid resting on the floor (a downward-facing surface from the
//             feet up), which keeps the inside of tall furniture and thick walls out of free space;
//   3. erosion by the agent radius against the exact part of each blocked cell that is covered,
//      so a wall in the middle of a cell does not cost a whole cell of clearance.
#include "sims/nav/nav_grid.h"

#include <Eigen/Geometry>
#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <queue>
#include <set>
#include <sstream>

namespace segnav::sim::nav {
namespace {

// Habitat / Recast call a surface walkable below a 45° slope; normal.y > 0.7 is ~45.6°.
constexpr float kWalkableNormalY = 0.7f;
// A downward-facing surface this close below the floor still counts as resting on it.
constexpr float kRestingTolerance = 1e-3f;
// Largest grid we build; beyond this the scene is almost certainly in the wrong units.
constexpr long long kMaxCells = 100'000'000;

struct Box2 {  // an (x, z) rectangle; empty while min > max
  float x0 = std::numeric_limits<float>::infinity(), z0 = x0;
  float x1 = -std::numeric_limits<float>::infinity(), z1 = x1;
  void extend(float x, float z) {
    x0 = std::min(x0, x);
    z0 = std::min(z0, z);
    x1 = std::max(x1, x);
    z1 = std::max(z1, z);
  }
  void extend(const Box2& b) {
    x0 = std::min(x0, b.x0);
    z0 = std::min(z0, b.z0);
    x1 = std::max(x1, b.x1);
    z1 = std::max(z1, b.z1);
  }
};

// A convex polygon of at most 3 + 4 vertices: a triangle clipped by the four sides of a cell.
struct Poly {
  std::array<Eigen::Vector3f, 8> v;
  int n = 0;
};

// Keeps the part of `in` with sign * (coordinate `axis` - bound) >= 0.
void clip(const Poly& in, Poly& out, int axis, float bound, float sign) {
  out.n = 0;
  for (int k = 0; k < in.n; ++k) {
    const Eigen::Vector3f& a = in.v[static_cast<std::size_t>(k)];
    const Eigen::Vector3f& b = in.v[static_cast<std::size_t>((k + 1) % in.n)];
    const float da = sign * (a[axis] - bound), db = sign * (b[axis] - bound);
    if (da >= 0.f) out.v[static_cast<std::size_t>(out.n++)] = a;
    if ((da >= 0.f) != (db >= 0.f)) {
      const float t = da / (da - db);
      out.v[static_cast<std::size_t>(out.n++)] = a + t * (b - a);
    }
  }
}

enum class Facing { kUp, kDown, kSide };

struct PreparedTriangle {
  std::array<Eigen::Vector3f, 3> v;  // the vertices, nudged as explained in build()
  Facing facing = Facing::kSide;
  float y0 = 0, y1 = 0;  // height range
  Box2 box;              // (x, z) range
};

// Part of `t` above the cell (i, j) of the grid, or n == 0 when it does not overlap the cell's
// interior. `eps` shrinks the cell so that a triangle only touching a cell's side is not in it.
bool clip_to_cell(const PreparedTriangle& t, float x0, float z0, float cs, float eps, Poly& out) {
  Poly tri, a;
  tri.n = 3;
  for (int k = 0; k < 3; ++k) tri.v[static_cast<std::size_t>(k)] = t.v[static_cast<std::size_t>(k)];
  clip(tri, a, 0, x0 + eps, 1.f);
  if (a.n == 0) return false;
  clip(a, out, 0, x0 + cs - eps, -1.f);
  if (out.n == 0) return false;
  clip(out, a, 2, z0 + eps, 1.f);
  if (a.n == 0) return false;
  clip(a, out, 2, z0 + cs - eps, -1.f);
  return out.n > 0;
}

std::string format_heights(const std::set<int>& centimetres) {
  std::ostringstream s;
  int shown = 0;
  for (int cm : centimetres) {
    if (shown++ == 12) {
      s << ", ...";
      break;
    }
    s << (shown > 1 ? ", " : "") << static_cast<float>(cm) / 100.f;
  }
  return s.str();
}

// The grid's cells in world terms: cell (i, j) spans [x0, x0 + cs) x [z0, z0 + cs) with
// x0 = origin.x + i cs, z0 = origin.y + j cs.
struct CellFrame {
  Eigen::Vector2f origin;
  int width = 0, height = 0;
  float cs = 0, eps = 0;
  int index(int i, int j) const { return j * width + i; }
  float x0(int i) const { return origin.x() + static_cast<float>(i) * cs; }
  float z0(int j) const { return origin.y() + static_cast<float>(j) * cs; }
  float centre_x(int i) const { return origin.x() + (static_cast<float>(i) + 0.5f) * cs; }
  float centre_z(int j) const { return origin.y() + (static_cast<float>(j) + 0.5f) * cs; }
};

constexpr float kNoFloor = -std::numeric_limits<float>::infinity();

// Prepares triangles once. Vertical faces are nudged a hair towards their back side (into the
// solid they bound) so that a face lying exactly on a cell border blocks the cell behind it and
// not the free cell in front of it. Only geometry that can be a floor or can be inside some
// agent's body is kept; the heights of every upward face go to `up_heights_cm` for the error
// that names them.
std::vector<PreparedTriangle> prepare_triangles(const Scene& scene, const AgentSpec& agent, float eps,
                                                std::set<int>& up_heights_cm) {
  const float fh = agent.floor_height, climb = agent.max_climb, body = agent.height;
  std::vector<PreparedTriangle> tris;
  tris.reserve(scene.triangles.size());
  for (std::size_t t = 0; t < scene.triangles.size(); ++t) {
    const auto& idx = scene.triangles[t];
    const Eigen::Vector3f a = scene.positions[idx[0]], b = scene.positions[idx[1]],
                          c = scene.positions[idx[2]];
    const Eigen::Vector3f cross = (b - a).cross(c - a);
    const float len = cross.norm();
    if (!(len > 1e-12f)) continue;  // degenerate: no surface
    const Eigen::Vector3f normal = cross / len;
    PreparedTriangle p;
    p.facing = normal.y() > kWalkableNormalY ? Facing::kUp : Facing::kSide;
    if (normal.y() < -kWalkableNormalY) {
      const int inst = t < scene.triangle_instance.size() ? scene.triangle_instance[t] : -1;
      // The back of a double-sided floor is not a solid resting on the floor.
      const bool is_floor = inst >= 0 && static_cast<std::size_t>(inst) < scene.instances.size() &&
                            scene.instances[static_cast<std::size_t>(inst)].category ==
                                category::kFloor;
      if (!is_floor) p.facing = Facing::kDown;
    }
    Eigen::Vector3f shift = Eigen::Vector3f::Zero();
    const Eigen::Vector2f nxz(normal.x(), normal.z());
    if (nxz.norm() > 1e-3f) {
      const Eigen::Vector2f d = -nxz.normalized() * (2.f * eps);
      shift = Eigen::Vector3f(d.x(), 0.f, d.y());
    }
    p.v = {a + shift, b + shift, c + shift};
    p.y0 = std::min({a.y(), b.y(), c.y()});
    p.y1 = std::max({a.y(), b.y(), c.y()});
    for (const auto& v : p.v) p.box.extend(v.x(), v.z());
    if (p.facing == Facing::kUp) up_heights_cm.insert(static_cast<int>(std::lround((p.y0 + p.y1) * 50.f)));
    if (p.y1 < fh - climb - kRestingTolerance || p.y0 > fh + climb + body) continue;
    tris.push_back(p);
  }
  return tris;
}

// Calls fn(cell index, clipped polygon) for every cell t overlaps.
template <typename Fn>
void for_each_cell(const CellFrame& g, const PreparedTriangle& t, Fn&& fn) {
  const int i0 = std::max(0, static_cast<int>(std::floor((t.box.x0 - g.origin.x()) / g.cs)));
  const int i1 = std::min(g.width - 1, static_cast<int>(std::floor((t.box.x1 - g.origin.x()) / g.cs)));
  const int j0 = std::max(0, static_cast<int>(std::floor((t.box.z0 - g.origin.y()) / g.cs)));
  const int j1 = std::min(g.height - 1, static_cast<int>(std::floor((t.box.z1 - g.origin.y()) / g.cs)));
  Poly part;
  for (int j = j0; j <= j1; ++j)
    for (int i = i0; i <= i1; ++i)
      if (clip_to_cell(t, g.x0(i), g.z0(j), g.cs, g.eps, part)) fn(g.index(i, j), part);
}

std::pair<float, float> y_range(const Poly& p) {
  float lo = p.v[0].y(), hi = lo;
  for (int k = 1; k < p.n; ++k) {
    lo = std::min(lo, p.v[static_cast<std::size_t>(k)].y());
    hi = std::max(hi, p.v[static_cast<std::size_t>(k)].y());
  }
  return {lo, hi};
}

// Step 1: each cell's floor, the highest upward surface within max_climb of floor_height
// (kNoFloor where there is none).
std::vector<float> floor_heights(const CellFrame& g, const std::vector<PreparedTriangle>& tris, const AgentSpec& agent) {
  const float fh = agent.floor_height, climb = agent.max_climb;
  std::vector<float> floor_y(static_cast<std::size_t>(g.width) * g.height, kNoFloor);
  for (const auto& t : tris) {
    if (t.facing != Facing::kUp || t.y1 < fh - climb || t.y0 > fh + climb) continue;
    for_each_cell(g, t, [&](int c, const Poly& part) {
      const auto [lo, hi] = y_range(part);
      if (hi < fh - climb || lo > fh + climb) return;
      floor_y[static_cast<std::size_t>(c)] = std::max(floor_y[static_cast<std::size_t>(c)], std::min(hi, fh + climb));
    });
  }
  return floor_y;
}

// Step 2: body clearance. A cell is blocked by geometry inside the agent's body above its floor,
// or resting on it; blocked cells remember which part of them is covered (`cover`), which
// erosion measures against. A cell without floor is covered whole.
void block_cells(const CellFrame& g, const std::vector<PreparedTriangle>& tris, const AgentSpec& agent,
                 const std::vector<float>& floor_y, std::vector<std::uint8_t>& blocked, std::vector<Box2>& cover) {
  const float climb = agent.max_climb, body = agent.height, eps = g.eps;
  const std::size_t n = floor_y.size();
  blocked.assign(n, 0);
  cover.assign(n, Box2{});
  for (const auto& t : tris) {
    for_each_cell(g, t, [&](int c, const Poly& part) {
      const float f = floor_y[static_cast<std::size_t>(c)];
      if (f == kNoFloor) return;
      const auto [lo, hi] = y_range(part);
      const bool in_body = hi > f + climb + eps && lo < f + body - eps;
      const bool resting = t.facing == Facing::kDown && hi >= f - kRestingTolerance && lo < f + body;
      if (!in_body && !resting) return;
      blocked[static_cast<std::size_t>(c)] = 1;
      for (int k = 0; k < part.n; ++k)
        cover[static_cast<std::size_t>(c)].extend(part.v[static_cast<std::size_t>(k)].x(),
                                                  part.v[static_cast<std::size_t>(k)].z());
    });
  }
  for (std::size_t c = 0; c < n; ++c)
    if (floor_y[c] == kNoFloor) {
      const int i = static_cast<int>(c) % g.width, j = static_cast<int>(c) / g.width;
      cover[c] = Box2{g.x0(i), g.z0(j), g.x0(i) + g.cs, g.z0(j) + g.cs};
    }
}

// Step 3: erosion. Each walkable cell's clearance is the distance from its centre to the nearest
// covered part of an obstacle cell within `reach` cells (beyond that it cannot matter).
std::vector<float> clearances(const CellFrame& g, const std::vector<std::uint8_t>& walkable,
                              const std::vector<Box2>& cover, int reach) {
  const std::size_t n = walkable.size();
  const int w = g.width, h = g.height;
  auto at = [&](int i, int j) { return static_cast<std::size_t>(g.index(i, j)); };
  // Obstacles that have a walkable cell within `reach` (a separable max filter) are the only
  // ones that can erode anything.
  std::vector<std::uint8_t> near_rows(n, 0), near(n, 0);
  for (int j = 0; j < h; ++j)
    for (int i = 0; i < w; ++i) {
      if (!walkable[at(i, j)]) continue;
      for (int di = std::max(0, i - reach); di <= std::min(w - 1, i + reach); ++di) near_rows[at(di, j)] = 1;
    }
  for (int j = 0; j < h; ++j)
    for (int i = 0; i < w; ++i) {
      if (!near_rows[at(i, j)]) continue;
      for (int dj = std::max(0, j - reach); dj <= std::min(h - 1, j + reach); ++dj) near[at(i, dj)] = 1;
    }
  std::vector<float> clearance(n, std::numeric_limits<float>::infinity());
  for (int j = 0; j < h; ++j)
    for (int i = 0; i < w; ++i) {
      const std::size_t o = at(i, j);
      if (walkable[o] || !near[o]) continue;
      const Box2& b = cover[o];
      for (int cj = std::max(0, j - reach); cj <= std::min(h - 1, j + reach); ++cj) {
        const float cz = g.centre_z(cj);
        const float dz = std::max({b.z0 - cz, 0.f, cz - b.z1});
        for (int ci = std::max(0, i - reach); ci <= std::min(w - 1, i + reach); ++ci) {
          const std::size_t c = at(ci, cj);
          if (!walkable[c]) continue;
          const float cx = g.centre_x(ci);
          const float dx = std::max({b.x0 - cx, 0.f, cx - b.x1});
          clearance[c] = std::min(clearance[c], std::sqrt(dx * dx + dz * dz));
        }
      }
    }
  return clearance;
}
}  // namespace

NavGrid::NavGrid(const Scene& scene, const AgentSpec& agent) : agent_(agent) {
  SEGNAV_CHECK(agent.cell_size > 0.f && agent.radius >= 0.f && agent.height > 0.f &&
                   agent.max_climb >= 0.f,
               "navigation agent: cell_size and height must be > 0 and radius, max_climb >= 0 "
               "(got cell_size " + std::to_string(agent.cell_size) + ", radius " +
                   std::to_string(agent.radius) + ", height " + std::to_string(agent.height) +
                   ", max_climb " + std::to_string(agent.max_climb) + ")");
  SEGNAV_CHECK(!scene.triangles.empty(),
               "scene '" + scene.name + "' has no triangles, so nothing is navigable");
  cell_size_ = agent.cell_size;
  inv_cell_size_ = 1.f / cell_size_;
  build(scene);
  build_islands();
}

void NavGrid::build(const Scene& scene) {
  const float cs = cell_size_;
  const Bounds bounds = scene.bounds();
  // One cell of margin on every side: it has no floor, so erosion keeps the agent's disk from
  // hanging over the edge of a floor that ends at the scene bounds.
  origin_ = Eigen::Vector2f(bounds.min.x() - cs, bounds.min.z() - cs);
  const long long w = static_cast<long long>(std::ceil((bounds.max.x() - bounds.min.x()) / cs)) + 2;
  const long long h = static_cast<long long>(std::ceil((bounds.max.z() - bounds.min.z()) / cs)) + 2;
  SEGNAV_CHECK(w * h <= kMaxCells,
               "scene '" + scene.name + "' spans " + std::to_string(bounds.max.x() - bounds.min.x()) +
                   " x " + std::to_string(bounds.max.z() - bounds.min.z()) +
                   " m, which is " + std::to_string(w * h) + " navigation cells of " +
                   std::to_string(cs) + " m; check that the scene is in metres or raise cell_size");
  width_ = static_cast<int>(w);
  height_ = static_cast<int>(h);
  const std::size_t n = static_cast<std::size_t>(w * h);
  const float fh = agent_.floor_height, climb = agent_.max_climb, body = agent_.height;
  const CellFrame frame{origin_, width_, height_, cs, 1e-4f * cs};

  std::set<int> up_heights_cm;
  const auto tris = prepare_triangles(scene, agent_, frame.eps, up_heights_cm);

  const std::vector<float> floor_y = floor_heights(frame, tris, agent_);
  std::size_t floor_cells = 0;
  for (float y : floor_y) floor_cells += y != kNoFloor;
  if (floor_cells == 0) {
    SEGNAV_CHECK(!up_heights_cm.empty(),
                 "scene '" + scene.name + "': no floor: no upward-facing surface (normal.y > 0.7) "
                 "anywhere; check the mesh's up axis (segnav uses +Y up) and face winding");
    throw Error("scene '" + scene.name + "': no floor within " + std::to_string(climb) +
                " m of floor_height " + std::to_string(fh) +
                " m; upward-facing surfaces were seen at heights (m): " +
                format_heights(up_heights_cm) + "; set the agent's floor_height to one of them");
  }

  std::vector<std::uint8_t> blocked;
  std::vector<Box2> cover;
  block_cells(frame, tris, agent_, floor_y, blocked, cover);
  std::vector<std::uint8_t> walkable(n, 0);
  std::size_t walkable_cells = 0;
  for (std::size_t c = 0; c < n; ++c) {
    walkable[c] = floor_y[c] != kNoFloor && !blocked[c];
    walkable_cells += walkable[c];
  }
  SEGNAV_CHECK(walkable_cells > 0,
               "scene '" + scene.name + "': floor found at " + std::to_string(floor_cells) +
                   " cells near height " + std::to_string(fh) +
                   " m, but every one has geometry between max_climb (" + std::to_string(climb) +
                   " m) and the agent height (" + std::to_string(body) +
                   " m) above it; is there a low ceiling or a lid over the floor?");

  const int reach = static_cast<int>(std::ceil(agent_.radius / cs)) + 1;
  const std::vector<float> clearance = clearances(frame, walkable, cover, reach);
  free_.assign(n, 0);
  std::size_t free_cells = 0;
  float best_clearance = 0.f;
  for (std::size_t c = 0; c < n; ++c) {
    if (!walkable[c]) continue;
    best_clearance = std::max(best_clearance, clearance[c]);
    // A disk that exactly touches an obstacle still fits (the margin absorbs float noise).
    free_[c] = clearance[c] >= agent_.radius - 1e-5f;
    free_cells += free_[c];
  }
  SEGNAV_CHECK(free_cells > 0,
               "scene '" + scene.name + "': floor found (" + std::to_string(walkable_cells) +
                   " walkable cells) but the agent radius " + std::to_string(agent_.radius) +
                   " m erodes all of it: the largest clearance to an obstacle is " +
                   std::to_string(best_clearance) +
                   " m; use a smaller agent radius or check that doorways are wide enough");
  floor_y_.resize(n);
  for (std::size_t c = 0; c < n; ++c) floor_y_[c] = floor_y[c] == kNoFloor ? fh : floor_y[c];
}

void NavGrid::build_islands() {
  const std::size_t n = free_.size();
  island_.assign(n, -1);
  std::vector<int> sizes;
  std::vector<std::int32_t> stack;
  for (std::size_t s = 0; s < n; ++s) {
    if (!free_[s] || island_[s] >= 0) continue;
    const int id = static_cast<int>(sizes.size());
    int size = 0;
    island_[s] = id;
    stack.push_back(static_cast<std::int32_t>(s));
    while (!stack.empty()) {
      const int c = stack.back();
      stack.pop_back();
      ++size;
      const int ci = c % width_, cj = c / width_;
      for (int dj = -1; dj <= 1; ++dj)
        for (int di = -1; di <= 1; ++di) {
          const int i = ci + di, j = cj + dj;
          if (!in_bounds(i, j)) continue;
          const std::size_t k = static_cast<std::size_t>(index(i, j));
          if (free_[k] && island_[k] < 0) {
            island_[k] = id;
            stack.push_back(static_cast<std::int32_t>(k));
          }
        }
    }
    sizes.push_back(size);
  }
  // Renumber largest first so that island 0 is the main floor.
  std::vector<int> order(sizes.size());
  for (std::size_t k = 0; k < order.size(); ++k) order[k] = static_cast<int>(k);
  std::stable_sort(order.begin(), order.end(), [&](int a, int b) {
    return sizes[static_cast<std::size_t>(a)] > sizes[static_cast<std::size_t>(b)];
  });
  std::vector<int> rename(sizes.size());
  island_sizes_.resize(sizes.size());
  for (std::size_t k = 0; k < order.size(); ++k) {
    rename[static_cast<std::size_t>(order[k])] = static_cast<int>(k);
    island_sizes_[k] = sizes[static_cast<std::size_t>(order[k])];
  }
  island_offsets_.assign(island_sizes_.size() + 1, 0);
  for (std::size_t k = 0; k < island_sizes_.size(); ++k)
    island_offsets_[k + 1] = island_offsets_[k] + island_sizes_[k];
  cells_by_island_.resize(static_cast<std::size_t>(island_offsets_.back()));
  std::vector<std::int32_t> fill(island_offsets_.begin(), island_offsets_.end() - 1);
  for (std::size_t c = 0; c < n; ++c) {
    if (island_[c] < 0) continue;
    island_[c] = rename[static_cast<std::size_t>(island_[c])];
    cells_by_island_[static_cast<std::size_t>(fill[static_cast<std::size_t>(island_[c])]++)] =
        static_cast<std::int32_t>(c);
  }
}

Eigen::Vector3f NavGrid::cell_to_world(const Eigen::Vector2i& cell) const {
  const float y = in_bounds(cell.x(), cell.y()) ? floor_y_[static_cast<std::size_t>(index(cell.x(), cell.y()))]
                                                 : agent_.floor_height;
  return {origin_.x() + (static_cast<float>(cell.x()) + 0.5f) * cell_size_, y,
          origin_.y() + (static_cast<float>(cell.y()) + 0.5f) * cell_size_};
}

bool NavGrid::is_navigable(const Eigen::Vector3f& p, float max_y_delta) const {
  const int c = cell_index(p);
  return is_free(c) && std::abs(p.y() - floor_y_[static_cast<std::size_t>(c)]) <= max_y_delta;
}

int NavGrid::snap_cell(const Eigen::Vector3f& p, int island) const {
  SEGNAV_ASSERT(island >= -1 && island < island_count());
  auto wanted = [&](int c) { return free_[static_cast<std::size_t>(c)] && (island < 0 || island_[static_cast<std::size_t>(c)] == island); };
  const int own = cell_index(p);
  if (own >= 0 && wanted(own)) return own;
  const Eigen::Vector2i pc = world_to_cell(p);
  const Eigen::Vector2f pxz(p.x(), p.z());
  const int max_ring = std::max({std::abs(pc.x()), std::abs(pc.y()), std::abs(pc.x() - width_),
                                 std::abs(pc.y() - height_)}) + 1;
  int best = -1;
  float best_d2 = std::numeric_limits<float>::infinity();
  auto consider = [&](int i, int j) {
    if (!in_bounds(i, j)) return;
    const int c = index(i, j);
    if (!wanted(c)) return;
    const float d2 = (cell_center_xz(c) - pxz).squaredNorm();
    if (d2 < best_d2) best_d2 = d2, best = c;
  };
  for (int k = 1; k <= max_ring; ++k) {
    // Every cell of ring k is at least (k - 1) cells from p, so a found cell can only be beaten
    // by rings that are still that close.
    const float ring_min = static_cast<float>(k - 1) * cell_size_;
    if (best >= 0 && ring_min * ring_min > best_d2) break;
    for (int d = -k; d <= k; ++d) {
      consider(pc.x() + d, pc.y() - k);
      consider(pc.x() + d, pc.y() + k);
    }
    for (int d = -k + 1; d <= k - 1; ++d) {
      consider(pc.x() - k, pc.y() + d);
      consider(pc.x() + k, pc.y() + d);
    }
  }
  return best;
}

Eigen::Vector3f NavGrid::snap_point(const Eigen::Vector3f& p, int island) const {
  const int c = snap_cell(p, island);
  if (c < 0) return Eigen::Vector3f::Constant(std::numeric_limits<float>::quiet_NaN());
  return cell_to_world(c);
}

}  // namespace segnav::sim::nav
