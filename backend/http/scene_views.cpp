#include "backend/http/scene_views.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <opencv2/imgproc.hpp>
#include <string>

namespace segnav::backend::http {
namespace {

// A standing person's eye line is higher than the agent's 0.88 m camera: 1.2 m looks over beds
// and tables, so a room reads at a glance.
constexpr float kCameraHeight = 1.2f;
// Slightly down, so that the floor and the furniture on it fill the lower half of the view.
constexpr float kViewPitch = -0.2f;
// Wider than the agent's 79°, so that a view into a corner shows both walls that meet there.
constexpr float kViewHfovDeg = 90.f;
// Depth is judged at this size: enough to tell a wall from a room, a fraction of a millisecond a
// direction.
constexpr int kProbeSize = 24;
// Metres of clearance an eye gives up per metre it stands off its room's centre: the most open
// floor wins, but a room's middle beats an equally open nook.
constexpr float kOffCentreCost = 0.25f;
// The top-down map's own margin (top_down_map.cpp) on each side, metres.
constexpr float kMapMargin = 0.25f;

// Distance (cells) from every free cell of `grid` to the nearest blocked one; 0 where blocked.
cv::Mat clearance(const sim::nav::NavGrid& grid) {
  const cv::Mat free(grid.height(), grid.width(), CV_8UC1, const_cast<std::uint8_t*>(grid.free_mask().data()));
  cv::Mat distance;
  cv::distanceTransform(free, distance, cv::DIST_L2, 3);
  return distance;
}

// The free cell of the room's footprint with the most clearance (less kOffCentreCost per metre
// off its centre), or -1 when the footprint holds no free cell.
int open_cell(const sim::nav::NavGrid& grid, const cv::Mat& clear, const Eigen::Vector2f& min_xz,
              const Eigen::Vector2f& max_xz) {
  const Eigen::Vector2i lo = grid.world_to_cell({min_xz.x(), 0.f, min_xz.y()}).cwiseMax(0);
  const Eigen::Vector2i hi = grid.world_to_cell({max_xz.x(), 0.f, max_xz.y()}).cwiseMin(
      Eigen::Vector2i(grid.width() - 1, grid.height() - 1));
  const Eigen::Vector2f centre = (min_xz + max_xz) / 2;
  int best = -1;
  float best_score = 0.f;
  for (int j = lo.y(); j <= hi.y(); ++j)
    for (int i = lo.x(); i <= hi.x(); ++i) {
      const float cells = clear.at<float>(j, i);
      if (cells <= 0.f) continue;
      const int index = grid.index(i, j);
      const float score = cells * grid.cell_size() - kOffCentreCost * (grid.cell_center_xz(index) - centre).norm();
      if (best < 0 || score > best_score) {
        best = index;
        best_score = score;
      }
    }
  return best;
}

sim::render::CameraPose view_into(const Eigen::Vector2f& min_xz, const Eigen::Vector2f& max_xz, float floor_y,
                                  const sim::nav::NavGrid* grid, const cv::Mat& clear) {
  Eigen::Vector2f eye = (min_xz + max_xz) / 2;
  // Furniture often stands in the middle of a room; the most open floor sees past it.
  if (const int cell = grid ? open_cell(*grid, clear, min_xz, max_xz) : -1; cell >= 0) {
    const Eigen::Vector3f free = grid->cell_to_world(cell);
    eye = {free.x(), free.z()};
    floor_y = free.y();
  }
  const std::array<Eigen::Vector2f, 4> corners = {min_xz, max_xz, Eigen::Vector2f(min_xz.x(), max_xz.y()),
                                                  Eigen::Vector2f(max_xz.x(), min_xz.y())};
  Eigen::Vector2f far = corners[0];
  for (const auto& c : corners)
    if ((c - eye).squaredNorm() > (far - eye).squaredNorm()) far = c;
  const Eigen::Vector2f towards = far - eye;
  sim::render::CameraPose pose;
  pose.position = {eye.x(), floor_y + kCameraHeight, eye.y()};
  pose.yaw = std::atan2(-towards.x(), -towards.y());  // yaw 0 looks along -Z, positive yaw turns to -X
  pose.pitch = kViewPitch;
  return pose;
}

cv::Scalar kind_colour(sim::RoomKind kind) {
  // BGR, one per RoomKind in its order: kitchen, living room, bedroom, bathroom, hallway, office,
  // dining, laundry.
  static const std::array<cv::Scalar, sim::kRoomKindCount> colours = {
      cv::Scalar(0, 140, 255), cv::Scalar(60, 180, 75),  cv::Scalar(200, 80, 40),  cv::Scalar(200, 200, 0),
      cv::Scalar(128, 128, 0), cv::Scalar(180, 60, 160), cv::Scalar(40, 40, 200), cv::Scalar(140, 100, 60)};
  return colours[static_cast<std::size_t>(kind) % colours.size()];
}

// `text` centred in `box`, shrunk to fit its width, light on a dark outline so it reads on any floor.
void put_label(cv::Mat& image, const std::string& text, const cv::Rect& box) {
  const int font = cv::FONT_HERSHEY_SIMPLEX;
  int baseline = 0;
  double scale = 0.5;
  const cv::Size natural = cv::getTextSize(text, font, scale, 1, &baseline);
  if (natural.width > box.width - 6) scale *= std::max(0.5, (box.width - 6) / static_cast<double>(natural.width));
  const cv::Size size = cv::getTextSize(text, font, scale, 1, &baseline);
  const cv::Point origin(box.x + (box.width - size.width) / 2, box.y + (box.height + size.height) / 2);
  cv::putText(image, text, origin, font, scale, cv::Scalar(20, 20, 20), 3, cv::LINE_AA);
  cv::putText(image, text, origin, font, scale, cv::Scalar(255, 255, 255), 1, cv::LINE_AA);
}

}  // namespace

std::vector<sim::render::CameraPose> room_views(const sim::Scene& scene, const sim::nav::NavGrid* grid) {
  const sim::Bounds bounds = scene.bounds();
  const float floor_y = grid ? grid->agent().floor_height : bounds.min.y();
  const cv::Mat clear = grid ? clearance(*grid) : cv::Mat();
  std::vector<sim::render::CameraPose> views;
  for (const auto& room : scene.rooms) views.push_back(view_into(room.min_xz, room.max_xz, floor_y, grid, clear));
  if (views.empty())
    views.push_back(view_into({bounds.min.x(), bounds.min.z()}, {bounds.max.x(), bounds.max.z()}, floor_y, grid, clear));
  return views;
}

void face_most_open(sim::render::Renderer& renderer, sim::render::CameraPose& pose) {
  const auto probe = view_camera(kProbeSize, kProbeSize);
  const float start = pose.yaw;
  float best = -1.f;
  for (int k = 0; k < 8; ++k) {
    sim::render::CameraPose turned = pose;
    turned.yaw = start + static_cast<float>(k) * static_cast<float>(M_PI) / 4.f;
    sim::render::Frame frame;
    renderer.render(probe, turned, sim::render::kOutputDepth, frame);
    auto middle = frame.depth.begin() + static_cast<std::ptrdiff_t>(frame.depth.size() / 2);
    std::nth_element(frame.depth.begin(), middle, frame.depth.end());
    if (*middle > best) {
      best = *middle;
      pose.yaw = turned.yaw;
    }
  }
}

int view_count(const sim::Scene& scene) { return std::max(1, static_cast<int>(scene.rooms.size())); }

sim::render::CameraSpec view_camera(int width, int height) {
  sim::render::CameraSpec spec;
  spec.width = width;
  spec.height = height;
  spec.hfov_deg = kViewHfovDeg;
  spec.validate();
  return spec;
}

cv::Mat room_map(const sim::Scene& scene, const sim::nav::TopDownMap& map) {
  cv::Mat image = map.background().clone();
  std::vector<cv::Rect> boxes;
  for (const auto& room : scene.rooms) {
    const cv::Rect box(map.to_pixel({room.min_xz.x(), 0.f, room.min_xz.y()}),
                       map.to_pixel({room.max_xz.x(), 0.f, room.max_xz.y()}));
    cv::rectangle(image, box, kind_colour(room.kind), 2, cv::LINE_AA);
    boxes.push_back(box);
  }
  // Names after every outline, so that no outline crosses a name.
  for (std::size_t k = 0; k < boxes.size(); ++k) put_label(image, scene.rooms[k].name, boxes[k]);
  return image;
}

float map_scale(const sim::nav::NavGrid& grid, int long_side_px) {
  const float metres = static_cast<float>(std::max(grid.width(), grid.height())) * grid.cell_size() + 2 * kMapMargin;
  return static_cast<float>(long_side_px) / metres;
}

}  // namespace segnav::backend::http
