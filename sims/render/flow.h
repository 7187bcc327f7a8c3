// Optical flow and scene flow between two camera poses of a static scene, derived from the hit
// points of the first frame (reconstructed from its depth). Used by the downstream 3D tasks.
#pragma once

#include <vector>

#include "sims/render/camera.h"

namespace segnav::sim::render {

struct FlowField {
  int width = 0, height = 0;
  std::vector<float> optical;  // 2 per pixel: (du, dv) in pixels from frame a to frame b
  std::vector<float> scene;    // 3 per pixel: the point's camera-frame position in b minus in a
  std::vector<std::uint8_t> valid;  // 1 where frame a hit something that lies in front of b
};

// `depth_a` is frame a's depth (metres along the optical axis, 0 = no hit), width*height values.
FlowField compute_flow(const CameraSpec& spec, const CameraPose& pose_a,
                       const std::vector<float>& depth_a, const CameraPose& pose_b);

}  // namespace segnav::sim::render
