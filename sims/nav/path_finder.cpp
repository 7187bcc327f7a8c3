// Shortest paths from the Theta* parents of a distance field, and grid-checked motion.
#include "sims/nav/path_finder.h"

#include <algorithm>
#include <cmath>

namespace segnav::sim::nav {
namespace {

Scene geometry_of(const Scene& scene) {
  Scene s;
  s.name = scene.name;
  s.positions = scene.positions;
  s.triangles = scene.triangles;
  s.triangle_instance = scene.triangle_instance;
  s.instances = scene.instances;
  s.rooms = scene.rooms;
  return s;
}

}  // namespace

PathFinder::PathFinder(const Scene& scene, const AgentSpec& agent, std::size_t cache_capacity)
    : scene_(geometry_of(scene)), grid_(scene, agent), cache_(grid_, cache_capacity) {}

std::shared_ptr<const DistanceField> PathFinder::object_field(int instance,
                                                              float view_radius) const {
  return cache_.get(GeodesicCache::object_key(instance, view_radius), [&] {
    return object_goal_field(grid_, object_view_cells(instance, view_radius));
  });
}

std::vector<ViewCell> PathFinder::object_view_cells(int instance, float view_radius) const {
  return nav::object_view_cells(grid_, scene_, instance, view_radius);
}

float PathFinder::distance_off_grid(const DistanceField& field, const Eigen::Vector3f& p) const {
  const int c = grid_.snap_cell(p);
  if (c < 0) return kInfinity;
  return field.at(c) + (grid_.cell_center_xz(c) - Eigen::Vector2f(p.x(), p.z())).norm();
}

ShortestPath PathFinder::find_path(const Eigen::Vector3f& start,
                                   const Eigen::Vector3f& goal) const {
  return path_along(*goal_field(goal), start);
}

ShortestPath PathFinder::path_along(const DistanceField& goal, const Eigen::Vector3f& start) const {
  ShortestPath path;
  const DistanceField* field = &goal;
  const int s = grid_.is_free(grid_.cell_index(start)) ? grid_.cell_index(start)
                                                        : grid_.snap_cell(start);
  if (s < 0 || !field->reachable(s)) return path;
  path.geodesic_distance = distance(*field, start);

  // Each cell's straight line goes to its sight point (a parent cell's centre, or the goal
  // itself), so the chain of sight points is a path of exactly the field's length. Dropping
  // every point that the last kept one can see removes what is left of grid staircase.
  struct Corner {
    int cell;
    Eigen::Vector2f xz;
  };
  std::vector<Corner> chain{{s, {start.x(), start.z()}}};
  for (int c = s;;) {
    chain.push_back({field->parent(c), field->sight_point(c)});
    if (field->parent(c) == c) break;
    c = field->parent(c);
  }
  std::vector<Corner> kept{chain.front()};
  for (std::size_t k = 1; k < chain.size(); ++k) {
    if (k + 1 < chain.size() && line_of_sight(grid_, kept.back().cell, chain[k + 1].cell)) continue;
    kept.push_back(chain[k]);
  }
  for (const auto& corner : kept) {
    const Eigen::Vector3f p(corner.xz.x(), grid_.floor_y(corner.cell), corner.xz.y());
    if (path.points.empty() || (path.points.back() - p).norm() > 1e-6f) path.points.push_back(p);
  }
  path.points.front() = start;
  path.points.front().y() = grid_.floor_y(s);
  if (path.points.size() == 1) path.points.push_back(path.points.front());
  return path;
}

Eigen::Vector3f PathFinder::try_step(const Eigen::Vector3f& from, const Eigen::Vector3f& to,
                                     bool allow_sliding, bool* collided) const {
  const float cs = grid_.cell_size();
  Eigen::Vector3f p = from;
  if (!grid_.is_free(grid_.cell_index(p))) {
    const int c = grid_.snap_cell(p);
    if (c < 0) {
      if (collided) *collided = true;
      return from;
    }
    p = grid_.cell_to_world(c);
  }
  const Eigen::Vector3f delta(to.x() - p.x(), 0.f, to.z() - p.z());
  // Quarter-cell sub-steps: no sub-step can skip over a blocked cell.
  const int steps = std::max(1, static_cast<int>(std::ceil(delta.norm() / (0.25f * cs))));
  const Eigen::Vector3f sub = delta / static_cast<float>(steps);
  bool hit = false;
  auto free_at = [&](const Eigen::Vector3f& q) { return grid_.is_free(grid_.cell_index(q)); };
  for (int k = 0; k < steps; ++k) {
    const Eigen::Vector3f q = p + sub;
    if (free_at(q)) {
      p = q;
      continue;
    }
    hit = true;
    if (!allow_sliding) break;
    const Eigen::Vector3f qx = p + Eigen::Vector3f(sub.x(), 0.f, 0.f);
    const Eigen::Vector3f qz = p + Eigen::Vector3f(0.f, 0.f, sub.z());
    const bool can_x = std::abs(sub.x()) > 0.f && free_at(qx);
    const bool can_z = std::abs(sub.z()) > 0.f && free_at(qz);
    if (can_x && (!can_z || std::abs(sub.x()) >= std::abs(sub.z())))
      p = qx;
    else if (can_z)
      p = qz;
    else
      break;  // a corner: nothing to slide along
  }
  if (!hit && free_at(Eigen::Vector3f(to.x(), p.y(), to.z()))) p = to;  // no drift from sub-steps
  if (collided) *collided = hit;
  p.y() = grid_.floor_y(grid_.cell_index(p));
  return p;
}

}  // namespace segnav::sim::nav
