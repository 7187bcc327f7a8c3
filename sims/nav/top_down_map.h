// The top-down map every navigation paper shows: free space, walls, objects coloured by category,
// start, goal (and its view points), the path taken and the shortest path, the agent's pose.
// North-up (-Z up, +X right) at a fixed scale per scene. The static layer is drawn once per
// scene; a per-step draw copies it and adds the overlay, cheap enough for every step.
#pragma once

#include <Eigen/Core>
#include <opencv2/core.hpp>
#include <optional>
#include <vector>

#include "sims/nav/nav_grid.h"
#include "sims/scene/scene.h"

namespace segnav::sim::nav {

struct MapOverlay {
  std::optional<Eigen::Vector3f> start;
  std::vector<Eigen::Vector3f> goals;
  std::vector<Eigen::Vector3f> goal_view_points;
  std::vector<Eigen::Vector3f> path_taken;
  std::vector<Eigen::Vector3f> shortest_path;
  std::optional<Eigen::Vector3f> agent_position;
  float agent_yaw = 0;
};

class TopDownMap {
 public:
  // `pixels_per_metre` fixes the scale; 0 picks one so the longer side is about 400 pixels.
  TopDownMap(const Scene& scene, const NavGrid& grid, float pixels_per_metre = 0);

  const cv::Mat& background() const { return background_; }  // BGR
  float pixels_per_metre() const { return scale_; }
  cv::Point to_pixel(const Eigen::Vector3f& world) const;

  cv::Mat draw(const MapOverlay& overlay) const;
  void draw_into(const MapOverlay& overlay, cv::Mat& image) const;  // reuses image's buffer

 private:
  Eigen::Vector2f origin_;  // world (x, z) of pixel (0, 0)'s corner
  float scale_;
  cv::Mat background_;
};

}  // namespace segnav::sim::nav
