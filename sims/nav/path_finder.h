// The navigation queries a task asks of a scene, after habitat-sim's PathFinder: shortest paths,
// geodesic distances to points and objects, collision-checked steps, snapping. It owns the
// navigability grid and a cache of distance fields, so repeated queries for one goal are one
// array lookup. Not thread-safe (the cache): one PathFinder per environment worker.
#pragma once

#include <Eigen/Core>
#include <memory>
#include <vector>

#include "sims/nav/geodesic.h"
#include "sims/nav/nav_grid.h"
#include "sims/scene/scene.h"

namespace segnav::sim::nav {

// Habitat ObjectNav: an object's view points lie within 1.0 m of it (SegDT: success = stop
// within 1.0 m of the goal).
inline constexpr float kDefaultViewRadius = 1.0f;

struct ShortestPath {
  // start, the corners the path bends around, goal; empty when the goal is unreachable.
  std::vector<Eigen::Vector3f> points;
  float geodesic_distance = kInfinity;  // == PathFinder::geodesic_distance(start, goal)
  bool found() const { return !points.empty(); }
};

class PathFinder {
 public:
  // Builds the grid (throws segnav::Error when nothing is navigable). Keeps the scene's geometry
  // and instances (not its colours) for object queries.
  PathFinder(const Scene& scene, const AgentSpec& agent = {}, std::size_t cache_capacity = 256);

  const NavGrid& grid() const { return grid_; }

  ShortestPath find_path(const Eigen::Vector3f& start, const Eigen::Vector3f& goal) const;
  // The shortest path from `start` down any goal field (a point's, an object's, a category's).
  ShortestPath path_along(const DistanceField& field, const Eigen::Vector3f& start) const;

  // Moves from `from` towards `to` over free cells. Without sliding it stops at the first
  // blocked cell; with sliding it keeps the unblocked axis of the motion, sliding along walls
  // like Habitat's tryStep. *collided (if given) says whether anything blocked the motion.
  // The result's y is its cell's floor height.
  Eigen::Vector3f try_step(const Eigen::Vector3f& from, const Eigen::Vector3f& to,
                           bool allow_sliding, bool* collided = nullptr) const;

  Eigen::Vector3f snap_point(const Eigen::Vector3f& p, int island = -1) const {
    return grid_.snap_point(p, island);
  }
  bool is_navigable(const Eigen::Vector3f& p) const { return grid_.is_navigable(p); }

  // +inf when unreachable. A point off free space is measured from its nearest free cell.
  float geodesic_distance(const Eigen::Vector3f& a, const Eigen::Vector3f& b) const {
    return distance(*goal_field(b), a);
  }
  // Approximate geodesic distance to the object's surface (see object_goal_field); +inf when no
  // free cell lies within `view_radius` of the object or none of those is reachable.
  float geodesic_distance_to_object(const Eigen::Vector3f& a, int instance,
                                    float view_radius = kDefaultViewRadius) const {
    return distance(*object_field(instance, view_radius), a);
  }

  // The cached fields, for callers that query one goal many times (the follower, rewards).
  std::shared_ptr<const DistanceField> goal_field(const Eigen::Vector3f& goal) const {
    return cache_.point_field(goal);
  }
  std::shared_ptr<const DistanceField> object_field(int instance,
                                                    float view_radius = kDefaultViewRadius) const;
  std::vector<ViewCell> object_view_cells(int instance, float view_radius = kDefaultViewRadius) const;

  // Distance in `field` from p; unlike DistanceField::distance, a point whose cell is not free
  // is measured from its nearest free cell instead of returning +inf.
  float distance(const DistanceField& field, const Eigen::Vector3f& p) const {
    const int c = grid_.cell_index(p);
    if (grid_.is_free(c)) return field.distance(p);
    return distance_off_grid(field, p);
  }

 private:
  float distance_off_grid(const DistanceField& field, const Eigen::Vector3f& p) const;

  Scene scene_;  // geometry and instances only
  NavGrid grid_;
  mutable GeodesicCache cache_;
};

}  // namespace segnav::sim::nav
