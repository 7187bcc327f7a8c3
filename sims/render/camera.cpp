#include "sims/render/camera.h"

#include <cmath>
#include <string>

#include "sims/core/check.h"

namespace segnav::sim::render {

void CameraSpec::validate() const {
  SEGNAV_CHECK(width > 0 && width <= 8192, "camera width must be in 1..8192, got " + std::to_string(width));
  SEGNAV_CHECK(height > 0 && height <= 8192, "camera height must be in 1..8192, got " + std::to_string(height));
  SEGNAV_CHECK(hfov_deg > 0 && hfov_deg < 180, "camera hfov must be in (0, 180) degrees, got " + std::to_string(hfov_deg));
  SEGNAV_CHECK(near_m >= 0 && far_m > near_m, "camera depth range needs 0 <= near < far, got near " +
                                                  std::to_string(near_m) + ", far " + std::to_string(far_m));
}

CameraBasis::CameraBasis(const CameraPose& pose) : origin(pose.position) {
  const float sy = std::sin(pose.yaw), cy = std::cos(pose.yaw);
  const float sp = std::sin(pose.pitch), cp = std::cos(pose.pitch);
  forward = Eigen::Vector3f(-sy * cp, sp, -cy * cp);
  right = Eigen::Vector3f(cy, 0, -sy);
  up = Eigen::Vector3f(sy * sp, cp, cy * sp);
  if (pose.roll != 0.f) {  // skipped at 0 so unrolled poses keep their exact basis
    // Right-handed about forward: forward x up = right, forward x right = -up.
    const float sr = std::sin(pose.roll), cr = std::cos(pose.roll);
    const Eigen::Vector3f r = right, u = up;
    right = cr * r - sr * u;
    up = cr * u + sr * r;
  }
}

ImagePlane::ImagePlane(const CameraSpec& spec) {
  tan_x = std::tan(spec.hfov_deg * static_cast<float>(M_PI) / 360.f);
  tan_y = tan_x * static_cast<float>(spec.height) / static_cast<float>(spec.width);
}

Eigen::Vector3f pixel_ray(const CameraSpec& spec, const CameraBasis& basis, int px, int py) {
  const ImagePlane plane(spec);
  return basis.forward + plane.x_of(spec, static_cast<float>(px)) * basis.right +
         plane.y_of(spec, static_cast<float>(py)) * basis.up;
}

Eigen::Vector3f world_to_camera(const CameraBasis& basis, const Eigen::Vector3f& world) {
  const Eigen::Vector3f d = world - basis.origin;
  return {d.dot(basis.right), d.dot(basis.up), d.dot(basis.forward)};
}

Eigen::Vector3f camera_to_world(const CameraBasis& basis, const Eigen::Vector3f& c) {
  return basis.origin + c.x() * basis.right + c.y() * basis.up + c.z() * basis.forward;
}

Eigen::Vector2f project(const CameraSpec& spec, const Eigen::Vector3f& c) {
  const ImagePlane plane(spec);
  const float x = c.x() / c.z(), y = c.y() / c.z();
  return {(x / plane.tan_x + 1.f) * 0.5f * spec.width, (1.f - y / plane.tan_y) * 0.5f * spec.height};
}

}  // namespace segnav::sim::render
