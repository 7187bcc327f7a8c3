// Any-angle Dijkstra distance fields, object view cells, the per-goal cache and its benchmark.
#include "sims/nav/geodesic.h"

#include <algorithm>
#include <bit>
#include <chrono>
#include <functional>
#include <queue>
#include <random>

namespace segnav::sim::nav {

DistanceField::DistanceField(const NavGrid& grid)
    : origin_x_(grid.origin().x()),
      origin_z_(grid.origin().y()),
      cell_size_(grid.cell_size()),
      inv_cell_size_(1.f / grid.cell_size()),
      width_f_(static_cast<float>(grid.width())),
      height_f_(static_cast<float>(grid.height())),
      width_(grid.width()),
      height_(grid.height()),
      sight_(static_cast<std::size_t>(grid.cell_count())),
      parent_(static_cast<std::size_t>(grid.cell_count()), -1) {}

float DistanceField::at(int cell) const {
  const Sight& s = sight_[static_cast<std::size_t>(cell)];
  const float dx = origin_x_ + (static_cast<float>(cell % width_) + 0.5f) * cell_size_ - s.x;
  const float dz = origin_z_ + (static_cast<float>(cell / width_) + 0.5f) * cell_size_ - s.z;
  return s.d + std::sqrt(dx * dx + dz * dz);
}

bool line_of_sight(const NavGrid& grid, int a, int b) {
  // Walks the cells the segment between the two centres crosses, in order. Centre-to-centre
  // segments cross x borders at parameters (2k+1)/(2|dx|) and z borders at (2k+1)/(2|dz|), so
  // the comparison of the next crossings is exact in integers.
  const std::uint8_t* free = grid.free_mask().data();
  const int w = grid.width();
  int i = a % w, j = a / w;
  const int bi = b % w, bj = b / w;
  const int dx = bi - i, dz = bj - j;
  const int sx = dx > 0 ? 1 : -1, sz = dz > 0 ? 1 : -1;
  const long long ax = std::abs(dx), az = std::abs(dz);
  long long kx = 0, kz = 0;
  while (kx < ax || kz < az) {
    const long long ex = (2 * kx + 1) * az, ez = (2 * kz + 1) * ax;
    if (ex < ez) {
      i += sx, ++kx;
    } else if (ez < ex) {
      j += sz, ++kz;
    } else {  // exactly through a corner
      if (!free[j * w + i + sx] || !free[(j + sz) * w + i]) return false;
      i += sx, j += sz, ++kx, ++kz;
    }
    if (!free[j * w + i]) return false;
  }
  return true;
}

DistanceField compute_distance_field(const NavGrid& grid, const std::vector<GoalSource>& sources) {
  DistanceField field(grid);
  const int w = grid.width(), h = grid.height();
  const std::uint8_t* free = grid.free_mask().data();
  auto& sight = field.sight_;
  auto& parent = field.parent_;
  std::vector<float> dist(sight.size(), kInfinity);  // from each cell centre
  auto centre = [&](int c) { return grid.cell_center_xz(c); };

  using Item = std::pair<float, int>;
  std::priority_queue<Item, std::vector<Item>, std::greater<Item>> open;
  for (const auto& s : sources) {
    if (!grid.is_free(s.cell)) continue;
    const float d = s.initial + (centre(s.cell) - s.anchor).norm();
    if (d < dist[static_cast<std::size_t>(s.cell)]) {
      dist[static_cast<std::size_t>(s.cell)] = d;
      sight[static_cast<std::size_t>(s.cell)] = {s.anchor.x(), s.anchor.y(), s.initial};
      parent[static_cast<std::size_t>(s.cell)] = s.cell;
      open.emplace(d, s.cell);
    }
  }
  std::vector<std::uint8_t> closed(dist.size(), 0);
  constexpr int kDi[8] = {1, -1, 0, 0, 1, 1, -1, -1};
  constexpr int kDj[8] = {0, 0, 1, -1, 1, -1, 1, -1};
  while (!open.empty()) {
    const auto [d, c] = open.top();
    open.pop();
    if (closed[static_cast<std::size_t>(c)]) continue;
    closed[static_cast<std::size_t>(c)] = 1;
    const int ci = c % w, cj = c / w;
    const int p = parent[static_cast<std::size_t>(c)];
    const auto seen = sight[static_cast<std::size_t>(c)];  // c's straight-line point
    const Eigen::Vector2f pc = centre(c);
    for (int k = 0; k < 8; ++k) {
      const int ni = ci + kDi[k], nj = cj + kDj[k];
      if (ni < 0 || nj < 0 || ni >= w || nj >= h) continue;
      const int nb = nj * w + ni;
      if (!free[nb] || closed[static_cast<std::size_t>(nb)]) continue;
      const Eigen::Vector2f pn = centre(nb);
      // Theta*: go straight to the point c heads to when it is in sight (never longer than
      // via c's centre).
      const float via_sight = seen.d + (pn - Eigen::Vector2f(seen.x, seen.z)).norm();
      if (via_sight < dist[static_cast<std::size_t>(nb)] && line_of_sight(grid, p, nb)) {
        dist[static_cast<std::size_t>(nb)] = via_sight;
        sight[static_cast<std::size_t>(nb)] = seen;
        parent[static_cast<std::size_t>(nb)] = p;
        open.emplace(via_sight, nb);
        continue;
      }
      const float via_c = d + (pn - pc).norm();
      if (via_c < dist[static_cast<std::size_t>(nb)]) {
        dist[static_cast<std::size_t>(nb)] = via_c;
        sight[static_cast<std::size_t>(nb)] = {pc.x(), pc.y(), d};
        parent[static_cast<std::size_t>(nb)] = c;
        open.emplace(via_c, nb);
      }
    }
  }
  return field;
}

DistanceField compute_distance_field(const NavGrid& grid, const std::vector<int>& cells) {
  std::vector<GoalSource> sources;
  sources.reserve(cells.size());
  for (int c : cells)
    if (grid.is_free(c)) sources.push_back({c, grid.cell_center_xz(c), 0.f});
  return compute_distance_field(grid, sources);
}

DistanceField point_goal_field(const NavGrid& grid, const Eigen::Vector3f& goal) {
  const int s = grid.snap_cell(goal);
  if (s < 0) return DistanceField(grid);
  return compute_distance_field(grid, std::vector<GoalSource>{{s, {goal.x(), goal.z()}, 0.f}});
}

namespace {

// Distance from p to the triangle (a, b, c), all in (x, z); a degenerate (vertical) triangle is
// its edges.
Eigen::Vector2f nearest_on_triangle(const Eigen::Vector2f& p, const Eigen::Vector2f& a,
                                    const Eigen::Vector2f& b, const Eigen::Vector2f& c) {
  auto cross = [](const Eigen::Vector2f& u, const Eigen::Vector2f& v) {
    return u.x() * v.y() - u.y() * v.x();
  };
  const float area = cross(b - a, c - a);
  if (std::abs(area) > 1e-12f) {
    const float s0 = cross(b - a, p - a), s1 = cross(c - b, p - b), s2 = cross(a - c, p - c);
    if ((s0 >= 0 && s1 >= 0 && s2 >= 0) || (s0 <= 0 && s1 <= 0 && s2 <= 0)) return p;
  }
  auto segment = [](const Eigen::Vector2f& q, const Eigen::Vector2f& u, const Eigen::Vector2f& v) {
    const Eigen::Vector2f e = v - u;
    const float len2 = e.squaredNorm();
    const float t = len2 > 0 ? std::clamp((q - u).dot(e) / len2, 0.f, 1.f) : 0.f;
    return Eigen::Vector2f(u + t * e);
  };
  Eigen::Vector2f best = segment(p, a, b);
  for (const Eigen::Vector2f& q : {segment(p, b, c), segment(p, c, a)})
    if ((q - p).squaredNorm() < (best - p).squaredNorm()) best = q;
  return best;
}

}  // namespace

std::vector<ViewCell> object_view_cells(const NavGrid& grid, const Scene& scene, int instance,
                                        float radius) {
  SEGNAV_CHECK(instance >= 0 && static_cast<std::size_t>(instance) < scene.instances.size(),
               "object_view_cells: instance " + std::to_string(instance) + " is not in scene '" +
                   scene.name + "' (" + std::to_string(scene.instances.size()) + " instances)");
  const float cs = grid.cell_size();
  std::vector<float> best(static_cast<std::size_t>(grid.cell_count()), kInfinity);
  std::vector<Eigen::Vector2f> nearest(static_cast<std::size_t>(grid.cell_count()));
  std::vector<int> touched;
  for (std::size_t t = 0; t < scene.triangles.size(); ++t) {
    if (scene.triangle_instance[t] != instance) continue;
    const auto& idx = scene.triangles[t];
    auto xz = [&](std::uint32_t v) {
      return Eigen::Vector2f(scene.positions[v].x(), scene.positions[v].z());
    };
    const Eigen::Vector2f a = xz(idx[0]), b = xz(idx[1]), c = xz(idx[2]);
    const Eigen::Vector2f lo = a.cwiseMin(b).cwiseMin(c).array() - radius;
    const Eigen::Vector2f hi = a.cwiseMax(b).cwiseMax(c).array() + radius;
    const int i0 = std::max(0, static_cast<int>(std::floor((lo.x() - grid.origin().x()) / cs)));
    const int j0 = std::max(0, static_cast<int>(std::floor((lo.y() - grid.origin().y()) / cs)));
    const int i1 = std::min(grid.width() - 1, static_cast<int>(std::floor((hi.x() - grid.origin().x()) / cs)));
    const int j1 = std::min(grid.height() - 1, static_cast<int>(std::floor((hi.y() - grid.origin().y()) / cs)));
    for (int j = j0; j <= j1; ++j)
      for (int i = i0; i <= i1; ++i) {
        const int cell = grid.index(i, j);
        if (!grid.is_free(cell)) continue;
        const Eigen::Vector2f centre = grid.cell_center_xz(cell);
        const Eigen::Vector2f q = nearest_on_triangle(centre, a, b, c);
        const float d = (q - centre).norm();
        if (d > radius) continue;
        float& slot = best[static_cast<std::size_t>(cell)];
        if (slot == kInfinity) touched.push_back(cell);
        if (d < slot) {
          slot = d;
          nearest[static_cast<std::size_t>(cell)] = q;
        }
      }
  }
  std::sort(touched.begin(), touched.end());
  std::vector<ViewCell> cells;
  cells.reserve(touched.size());
  for (int cell : touched)
    cells.push_back({cell, best[static_cast<std::size_t>(cell)], nearest[static_cast<std::size_t>(cell)]});
  return cells;
}

DistanceField object_goal_field(const NavGrid& grid, const std::vector<ViewCell>& view_cells) {
  std::vector<GoalSource> sources;
  sources.reserve(view_cells.size());
  for (const auto& v : view_cells) sources.push_back({v.cell, v.nearest, 0.f});
  return compute_distance_field(grid, sources);
}

GeodesicCache::GeodesicCache(const NavGrid& grid, std::size_t capacity)
    : grid_(&grid), capacity_(std::max<std::size_t>(capacity, 1)) {}

GeodesicCache::Key GeodesicCache::point_key(const Eigen::Vector3f& goal) {
  return {std::bit_cast<std::uint32_t>(goal.x()), std::bit_cast<std::uint32_t>(goal.z())};
}

GeodesicCache::Key GeodesicCache::object_key(int instance, float radius) {
  // The top bit keeps object keys apart from point keys (whose `a` has 32 bits).
  return {(1ull << 63) | static_cast<std::uint32_t>(instance), std::bit_cast<std::uint32_t>(radius)};
}

std::shared_ptr<const DistanceField> GeodesicCache::point_field(const Eigen::Vector3f& goal) {
  return get(point_key(goal), [&] { return point_goal_field(*grid_, goal); });
}

void GeodesicCache::clear() {
  lru_.clear();
  index_.clear();
  last_.reset();
  last_key_ = {};
}

double bench_geodesic_queries(const NavGrid& grid, int queries, unsigned seed, int goals) {
  SEGNAV_CHECK(queries >= 1 && goals >= 1, "bench_geodesic_queries: queries and goals must be positive");
  std::mt19937 rng(seed);
  constexpr std::size_t kCapacity = 256;
  GeodesicCache cache(grid, kCapacity);
  const int distinct = std::min(goals, queries);
  std::vector<Eigen::Vector3f> targets(static_cast<std::size_t>(distinct));
  for (auto& g : targets) g = grid.random_navigable_point(rng, grid.largest_island());
  // Points inside free cells of the main island, jittered within their cell.
  constexpr int kPoints = 4096;
  std::vector<Eigen::Vector3f> points(kPoints);
  std::uniform_real_distribution<float> jitter(-0.49f * grid.cell_size(), 0.49f * grid.cell_size());
  for (auto& p : points)
    p = grid.random_navigable_point(rng, grid.largest_island()) +
        Eigen::Vector3f(jitter(rng), 0.f, jitter(rng));
  volatile float sink = 0;
  if (static_cast<std::size_t>(goals) <= kCapacity)
    for (const auto& g : targets) sink = cache.geodesic_distance(points[0], g);  // computes the fields
  const auto start = std::chrono::steady_clock::now();
  float sum = 0.f;
  for (int q = 0; q < queries; ++q)
    sum += cache.geodesic_distance(points[static_cast<std::size_t>(q & (kPoints - 1))],
                                   targets[static_cast<std::size_t>(q % distinct)]);
  const double seconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  sink = sum;
  (void)sink;
  return seconds > 0 ? static_cast<double>(queries) / seconds : 0.0;
}

}  // namespace segnav::sim::nav
