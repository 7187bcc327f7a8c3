// The navigability grid: a top-down raster of where an agent (a vertical cylinder) can stand,
// computed from a Scene's triangles. It is the one source of "free space" for geodesic distances,
// paths, the follower and top-down maps. It reads a Scene once and keeps no reference to it.
//
// Cells are indexed (i, j) with i along +X and j along +Z; the linear index is j * width() + i.
// A cell is free when a floor surface lies within the agent's climb of floor_height, nothing lies
// in the agent's body above that floor, and the agent's disk fits (free space eroded by radius).
#pragma once

#include <Eigen/Core>
#include <cmath>
#include <cstdint>
#include <random>
#include <vector>

#include "sims/core/check.h"
#include "sims/scene/scene.h"

namespace segnav::sim::nav {

// The agent's body for navigation. Defaults are the HM3D ObjectNav agent that SegDT uses
// (Habitat ObjectNav challenge config: radius 0.18 m, height 0.88 m, max climb 0.2 m) and
// Habitat's navmesh cell size of 0.05 m.
struct AgentSpec {
  float radius = 0.18f;
  float height = 0.88f;
  float max_climb = 0.2f;
  float floor_height = 0.f;  // the storey to navigate: floors within ±max_climb of this
  float cell_size = 0.05f;
};

class NavGrid {
 public:
  // Throws segnav::Error when nothing is navigable, saying why (no floor near floor_height, with
  // the heights that were seen; or floor found but blocked / eroded away by the agent radius).
  NavGrid(const Scene& scene, const AgentSpec& agent);

  int width() const { return width_; }
  int height() const { return height_; }
  int cell_count() const { return width_ * height_; }
  float cell_size() const { return cell_size_; }
  // World (x, z) of the grid's corner (cell (0,0) spans origin .. origin + cell_size).
  const Eigen::Vector2f& origin() const { return origin_; }
  const AgentSpec& agent() const { return agent_; }

  // The cell (i, j) containing p's (x, z); may lie outside the grid.
  Eigen::Vector2i world_to_cell(const Eigen::Vector3f& p) const {
    return {static_cast<int>(std::floor((p.x() - origin_.x()) * inv_cell_size_)),
            static_cast<int>(std::floor((p.z() - origin_.y()) * inv_cell_size_))};
  }
  // Linear index of p's cell, or -1 outside the grid. The hot path of every distance query.
  int cell_index(const Eigen::Vector3f& p) const {
    const float fx = (p.x() - origin_.x()) * inv_cell_size_;
    const float fz = (p.z() - origin_.y()) * inv_cell_size_;
    // Compare before converting so that NaN and huge values land outside.
    if (!(fx >= 0.f && fz >= 0.f && fx < static_cast<float>(width_) &&
          fz < static_cast<float>(height_)))
      return -1;
    return static_cast<int>(fz) * width_ + static_cast<int>(fx);
  }
  bool in_bounds(int i, int j) const { return i >= 0 && j >= 0 && i < width_ && j < height_; }
  int index(int i, int j) const { return j * width_ + i; }
  Eigen::Vector2i cell_of_index(int index) const { return {index % width_, index / width_}; }

  // Cell centre; y = the cell's floor height (floor_height where the cell has no floor).
  Eigen::Vector3f cell_to_world(const Eigen::Vector2i& cell) const;
  Eigen::Vector3f cell_to_world(int index) const { return cell_to_world(cell_of_index(index)); }
  // Cell centre in (x, z) only.
  Eigen::Vector2f cell_center_xz(int index) const {
    return {origin_.x() + (static_cast<float>(index % width_) + 0.5f) * cell_size_,
            origin_.y() + (static_cast<float>(index / width_) + 0.5f) * cell_size_};
  }

  bool is_free(int index) const { return index >= 0 && free_[static_cast<std::size_t>(index)]; }
  bool is_free(int i, int j) const { return in_bounds(i, j) && free_[index(i, j)]; }
  // p's cell is free and p is within max_y_delta of that cell's floor (Habitat: 0.5 m).
  bool is_navigable(const Eigen::Vector3f& p, float max_y_delta = 0.5f) const;
  float floor_y(int index) const { return floor_y_[static_cast<std::size_t>(index)]; }

  // The centre of the nearest free cell (in `island` unless -1). Returns p's own cell centre when
  // that cell is free (and in the island).
  Eigen::Vector3f snap_point(const Eigen::Vector3f& p, int island = -1) const;
  int snap_cell(const Eigen::Vector3f& p, int island = -1) const;

  // Islands: 8-connected components of free cells, numbered 0..island_count()-1, largest first.
  int island_count() const { return static_cast<int>(island_sizes_.size()); }
  int island_size(int island) const { return island_sizes_[static_cast<std::size_t>(island)]; }
  int largest_island() const { return 0; }
  // -1 for a point outside free space.
  int island_of(const Eigen::Vector3f& p) const { return island_of_cell(cell_index(p)); }
  int island_of_cell(int index) const {
    return index < 0 ? -1 : island_[static_cast<std::size_t>(index)];
  }
  // O(1): both points on free cells of the same island.
  bool is_reachable(const Eigen::Vector3f& a, const Eigen::Vector3f& b) const {
    const int ia = island_of(a);
    return ia >= 0 && ia == island_of(b);
  }

  // A uniformly drawn free cell centre, from `island` (-1: any free cell).
  template <class Rng>
  Eigen::Vector3f random_navigable_point(Rng& rng, int island = -1) const {
    SEGNAV_ASSERT(island >= -1 && island < island_count());
    const int begin = island < 0 ? 0 : island_offsets_[static_cast<std::size_t>(island)];
    const int end = island < 0 ? static_cast<int>(cells_by_island_.size())
                               : island_offsets_[static_cast<std::size_t>(island) + 1];
    std::uniform_int_distribution<int> pick(begin, end - 1);
    return cell_to_world(cells_by_island_[static_cast<std::size_t>(pick(rng))]);
  }

  // Raw rasters for drawing maps and for the geodesic code: one byte per cell, row-major
  // (j * width + i); 1 = free. island_ids: -1 outside free space.
  const std::vector<std::uint8_t>& free_mask() const { return free_; }
  const std::vector<std::int32_t>& island_ids() const { return island_; }
  // Free cells grouped by island (island k: [island_offsets()[k], island_offsets()[k+1])).
  const std::vector<std::int32_t>& cells_by_island() const { return cells_by_island_; }
  const std::vector<std::int32_t>& island_offsets() const { return island_offsets_; }
  int free_cell_count() const { return static_cast<int>(cells_by_island_.size()); }

 private:
  void build(const Scene& scene);
  void build_islands();

  AgentSpec agent_;
  float cell_size_ = 0.05f;
  float inv_cell_size_ = 20.f;
  Eigen::Vector2f origin_{0, 0};
  int width_ = 0, height_ = 0;
  std::vector<std::uint8_t> free_;
  std::vector<float> floor_y_;
  std::vector<std::int32_t> island_;
  std::vector<int> island_sizes_;
  std::vector<std::int32_t> cells_by_island_;
  std::vector<std::int32_t> island_offsets_;
};

}  // namespace segnav::sim::nav
