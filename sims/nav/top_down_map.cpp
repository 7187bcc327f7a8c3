#include "sims/nav/top_down_map.h"

#include <algorithm>
#include <cmath>
#include <opencv2/imgproc.hpp>

namespace segnav::sim::nav {
namespace {

const cv::Scalar kFree(235, 235, 235), kBlocked(120, 120, 120), kWall(60, 60, 60);
const cv::Scalar kStart(40, 160, 40), kGoal(40, 40, 220), kViewPoint(150, 150, 255),
    kTaken(200, 120, 30), kShortest(60, 200, 60), kAgent(0, 140, 255);

bool is_structure(CategoryId c) {
  return c == category::kFloor || c == category::kCeiling || c == category::kVoid;
}

}  // namespace

TopDownMap::TopDownMap(const Scene& scene, const NavGrid& grid, float pixels_per_metre) {
  const float margin = 0.25f;
  origin_ = grid.origin() - Eigen::Vector2f(margin, margin);
  const Eigen::Vector2f extent(grid.width() * grid.cell_size() + 2 * margin,
                               grid.height() * grid.cell_size() + 2 * margin);
  scale_ = pixels_per_metre > 0 ? pixels_per_metre : 400.f / std::max(extent.x(), extent.y());
  const int w = std::max(1, static_cast<int>(std::ceil(extent.x() * scale_)));
  const int h = std::max(1, static_cast<int>(std::ceil(extent.y() * scale_)));
  background_ = cv::Mat(h, w, CV_8UC3, kBlocked);

  // Free space from the grid, one filled rectangle per free cell.
  const float floor = grid.agent().floor_height;
  for (int index = 0; index < grid.cell_count(); ++index) {
    if (!grid.is_free(index)) continue;
    const Eigen::Vector2f c = grid.cell_center_xz(index);
    const float half = grid.cell_size() / 2;
    const cv::Point a = to_pixel({c.x() - half, floor, c.y() - half});
    const cv::Point b = to_pixel({c.x() + half, floor, c.y() + half});
    cv::rectangle(background_, a, b - cv::Point(1, 1) + cv::Point(b.x == a.x, b.y == a.y), kFree, cv::FILLED);
  }
  // Objects and walls: their triangles between ankle and head height, projected.
  const float low = floor + 0.05f, high = floor + 2.2f;
  for (std::size_t t = 0; t < scene.triangles.size(); ++t) {
    const Instance& inst = scene.instances[static_cast<std::size_t>(scene.triangle_instance[t])];
    if (is_structure(inst.category)) continue;
    const auto& tri = scene.triangles[t];
    float lo = 1e9f, hi = -1e9f;
    cv::Point points[3];
    for (int k = 0; k < 3; ++k) {
      const Eigen::Vector3f& p = scene.positions[tri[k]];
      lo = std::min(lo, p.y());
      hi = std::max(hi, p.y());
      points[k] = to_pixel(p);
    }
    if (hi < low || lo > high) continue;
    const auto& rgb = category_info(inst.category).color;
    const cv::Scalar color = inst.category == category::kWall ? kWall : cv::Scalar(rgb[2], rgb[1], rgb[0]);
    cv::fillConvexPoly(background_, points, 3, color, cv::LINE_8);
  }
}

cv::Point TopDownMap::to_pixel(const Eigen::Vector3f& world) const {
  return {static_cast<int>(std::floor((world.x() - origin_.x()) * scale_)),
          static_cast<int>(std::floor((world.z() - origin_.y()) * scale_))};
}

cv::Mat TopDownMap::draw(const MapOverlay& overlay) const {
  cv::Mat image;
  draw_into(overlay, image);
  return image;
}

void TopDownMap::draw_into(const MapOverlay& overlay, cv::Mat& image) const {
  background_.copyTo(image);
  const int r = std::max(2, static_cast<int>(scale_ * 0.12f));
  auto polyline = [&](const std::vector<Eigen::Vector3f>& path, const cv::Scalar& color, int thickness) {
    if (path.size() < 2) return;
    std::vector<cv::Point> points;
    points.reserve(path.size());
    for (const auto& p : path) points.push_back(to_pixel(p));
    cv::polylines(image, points, false, color, thickness, cv::LINE_AA);
  };
  for (const auto& vp : overlay.goal_view_points) cv::circle(image, to_pixel(vp), 1, kViewPoint, cv::FILLED);
  polyline(overlay.shortest_path, kShortest, 1);
  polyline(overlay.path_taken, kTaken, 2);
  if (overlay.start) cv::circle(image, to_pixel(*overlay.start), r, kStart, cv::FILLED, cv::LINE_AA);
  for (const auto& g : overlay.goals) cv::drawMarker(image, to_pixel(g), kGoal, cv::MARKER_STAR, 3 * r, 2);
  if (overlay.agent_position) {
    const cv::Point p = to_pixel(*overlay.agent_position);
    const Eigen::Vector3f ahead =
        *overlay.agent_position + 0.4f * Eigen::Vector3f(-std::sin(overlay.agent_yaw), 0, -std::cos(overlay.agent_yaw));
    cv::circle(image, p, r, kAgent, cv::FILLED, cv::LINE_AA);
    cv::arrowedLine(image, p, to_pixel(ahead), kAgent, 2, cv::LINE_AA, 0, 0.4);
  }
}

}  // namespace segnav::sim::nav
