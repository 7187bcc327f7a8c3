// Geodesic distance fields on the navigability grid, and a cache of them per goal.
//
// A field holds, per free cell, the length of the shortest obstacle-free path from the cell centre
// to the goal (+inf where the goal cannot be reached). It is computed once per goal with an
// any-angle Dijkstra (Theta*-style: a cell inherits its neighbour's parent whenever it can see
// it), so distances follow straight lines in any direction instead of the 8 grid directions
// (plain 8-connected Dijkstra overestimates by up to 8%). After that a query is one array load.
//
// A query from a continuous point p is field[cell(p)] + |p - centre(cell(p))| in (x, z): cheap,
// consistent everywhere, and at most half a cell diagonal above the exact value.
#pragma once

#include <Eigen/Core>
#include <cmath>
#include <cstdint>
#include <limits>
#include <list>
#include <memory>
#include <unordered_map>
#include <vector>

#include "sims/nav/nav_grid.h"
#include "sims/scene/scene.h"

namespace segnav::sim::nav {

inline constexpr float kInfinity = std::numeric_limits<float>::infinity();

// Where a goal set starts: a free cell, the point inside or next to it that distances are
// measured to in a straight line (the goal point, or an object's nearest surface point), and a
// cost already spent at that point.
struct GoalSource {
  int cell = -1;
  Eigen::Vector2f anchor{0, 0};  // (x, z)
  float initial = 0.f;
};

class DistanceField {
 public:
  DistanceField() = default;
  explicit DistanceField(const NavGrid& grid);

  // Geodesic distance (metres) from p to the goal; +inf off free space or when unreachable.
  // Each cell keeps the point its shortest path heads to in a straight line and that point's
  // distance, so a query is exact for any p inside the cell, not just its centre.
  float distance(const Eigen::Vector3f& p) const {
    const float fx = (p.x() - origin_x_) * inv_cell_size_;
    const float fz = (p.z() - origin_z_) * inv_cell_size_;
    if (!(fx >= 0.f && fz >= 0.f && fx < width_f_ && fz < height_f_)) return kInfinity;
    const Sight& s = sight_[static_cast<std::size_t>(static_cast<int>(fz) * width_ + static_cast<int>(fx))];
    const float dx = p.x() - s.x, dz = p.z() - s.z;
    return s.d + std::sqrt(dx * dx + dz * dz);
  }
  // Distance from a cell centre.
  float at(int cell) const;
  // The cell whose centre (or, for a goal cell, whose anchor) the shortest path from `cell`
  // heads to in a straight line: itself for a goal cell, -1 when unreachable.
  int parent(int cell) const { return parent_[static_cast<std::size_t>(cell)]; }
  // The point that straight line goes to (x, z).
  Eigen::Vector2f sight_point(int cell) const {
    const Sight& s = sight_[static_cast<std::size_t>(cell)];
    return {s.x, s.z};
  }
  bool reachable(int cell) const {
    return cell >= 0 && std::isfinite(sight_[static_cast<std::size_t>(cell)].d);
  }

  int width() const { return width_; }
  int height() const { return height_; }

 private:
  friend DistanceField compute_distance_field(const NavGrid&, const std::vector<GoalSource>&);
  struct Sight {
    float x = 0, z = 0, d = kInfinity;  // the visible point and its distance to the goal
  };
  float origin_x_ = 0, origin_z_ = 0, cell_size_ = 1, inv_cell_size_ = 1;
  float width_f_ = 0, height_f_ = 0;
  int width_ = 0, height_ = 0;
  std::vector<Sight> sight_;
  std::vector<std::int32_t> parent_;
};

// The field of a goal set. Sources on non-free cells are ignored; no usable source gives a
// field that is +inf everywhere.
DistanceField compute_distance_field(const NavGrid& grid, const std::vector<GoalSource>& sources);
// Goal cells entered at their centres.
DistanceField compute_distance_field(const NavGrid& grid, const std::vector<int>& cells);

// The field of a point goal: its nearest free cell, anchored at the goal point itself.
DistanceField point_goal_field(const NavGrid& grid, const Eigen::Vector3f& goal);

// True when the straight segment between the centres of cells a and b crosses free cells only
// (through a grid corner both side cells must be free).
bool line_of_sight(const NavGrid& grid, int a, int b);

// An object's "view points": the free cells whose centre lies within `radius` (x, z) of the 2D
// footprint of the instance's triangles, with that distance. Empty when none is that close.
struct ViewCell {
  int cell;
  float distance;           // from the cell centre to the object's footprint, metres
  Eigen::Vector2f nearest;  // the footprint point at that distance (x, z)
};
std::vector<ViewCell> object_view_cells(const NavGrid& grid, const Scene& scene, int instance,
                                        float radius);

// The field of an object: the path to a view cell, then straight to that cell's nearest
// footprint point, so values approximate the geodesic distance to the object's surface (the
// last leg is straight, and ends within `radius` of the object).
DistanceField object_goal_field(const NavGrid& grid, const std::vector<ViewCell>& view_cells);

// Fields per goal, least recently used evicted beyond `capacity`. Not thread-safe: keep one per
// worker. Fields are shared_ptr so that a caller may hold one past its eviction.
class GeodesicCache {
 public:
  explicit GeodesicCache(const NavGrid& grid, std::size_t capacity = 256);

  // Goal keys: a point goal is keyed by its exact (x, z); objects by instance and view radius.
  struct Key {
    std::uint64_t a = 0, b = 0;
    bool operator==(const Key&) const = default;
  };
  static Key point_key(const Eigen::Vector3f& goal);
  static Key object_key(int instance, float radius);

  std::shared_ptr<const DistanceField> point_field(const Eigen::Vector3f& goal);
  // `make` computes the field on a miss.
  template <class Make>
  std::shared_ptr<const DistanceField> get(const Key& key, Make&& make) {
    if (last_ && key == last_key_) return last_;
    auto it = index_.find(key);
    if (it != index_.end()) {
      lru_.splice(lru_.begin(), lru_, it->second);
    } else {
      ++misses_;
      lru_.emplace_front(key, std::make_shared<const DistanceField>(make()));
      index_[key] = lru_.begin();
      if (lru_.size() > capacity_) {
        index_.erase(lru_.back().first);
        lru_.pop_back();
      }
    }
    last_key_ = key;
    last_ = lru_.front().second;
    return last_;
  }

  // Geodesic distance from `from` to a point goal. Repeated queries for the same goal skip the
  // hash map (one key compare, one array load).
  float geodesic_distance(const Eigen::Vector3f& from, const Eigen::Vector3f& goal) {
    const Key key = point_key(goal);
    if (last_ && key == last_key_) return last_->distance(from);
    return point_field(goal)->distance(from);
  }

  std::size_t size() const { return lru_.size(); }
  std::size_t misses() const { return misses_; }
  void clear();

 private:
  struct KeyHash {
    std::size_t operator()(const Key& k) const {
      return static_cast<std::size_t>(k.a * 0x9E3779B97F4A7C15ull ^ (k.b + 0x632BE59BD9B4E019ull));
    }
  };
  using Entry = std::pair<Key, std::shared_ptr<const DistanceField>>;
  const NavGrid* grid_;
  std::size_t capacity_;
  std::list<Entry> lru_;
  std::unordered_map<Key, std::list<Entry>::iterator, KeyHash> index_;
  Key last_key_;
  std::shared_ptr<const DistanceField> last_;
  std::size_t misses_ = 0;
};

// Benchmark for `segnav bench`: `queries` geodesic_distance() calls from random points of the
// largest island, query q to goal q % goals of `goals` random goals; returns queries per second.
// The goals' fields are computed before timing starts when the cache holds them all (goals up
// to its capacity of 256: one goal is the cache's fast path, several interleaved go through its
// index); with more goals than that and than queries, every query computes a new field.
double bench_geodesic_queries(const NavGrid& grid, int queries = 10'000'000, unsigned seed = 1, int goals = 1);

}  // namespace segnav::sim::nav
