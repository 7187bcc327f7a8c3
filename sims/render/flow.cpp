#include "sims/render/flow.h"

#include "sims/core/check.h"

namespace segnav::sim::render {

FlowField compute_flow(const CameraSpec& spec, const CameraPose& pose_a,
                       const std::vector<float>& depth_a, const CameraPose& pose_b) {
  const std::size_t n = static_cast<std::size_t>(spec.width) * spec.height;
  SEGNAV_CHECK(depth_a.size() == n, "flow needs a depth image of " + std::to_string(n) +
                                        " pixels, got " + std::to_string(depth_a.size()));
  const CameraBasis a(pose_a), b(pose_b);
  FlowField flow;
  flow.width = spec.width;
  flow.height = spec.height;
  flow.optical.assign(2 * n, 0.f);
  flow.scene.assign(3 * n, 0.f);
  flow.valid.assign(n, 0);
  for (int py = 0; py < spec.height; ++py)
    for (int px = 0; px < spec.width; ++px) {
      const std::size_t i = static_cast<std::size_t>(py) * spec.width + px;
      const float depth = depth_a[i];
      if (depth <= 0.f) continue;
      const Eigen::Vector3f world = a.origin + depth * pixel_ray(spec, a, px, py);
      const Eigen::Vector3f in_a = world_to_camera(a, world);
      const Eigen::Vector3f in_b = world_to_camera(b, world);
      if (in_b.z() <= 1e-6f) continue;
      const Eigen::Vector2f uv_b = project(spec, in_b);
      flow.optical[2 * i] = uv_b.x() - (px + 0.5f);
      flow.optical[2 * i + 1] = uv_b.y() - (py + 0.5f);
      for (int k = 0; k < 3; ++k) flow.scene[3 * i + k] = in_b[k] - in_a[k];
      flow.valid[i] = 1;
    }
  return flow;
}

}  // namespace segnav::sim::render
