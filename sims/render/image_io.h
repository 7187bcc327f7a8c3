// Writing rendered frames as images (OpenCV): rgb.png, depth.png (16-bit millimetres),
// semantic.png (mpcat40 palette), instance.png (16-bit, instance index + 1, 0 = nothing),
// normals.png (world-frame normal n mapped to (n + 1) / 2); and flow between two poses:
// flow.flo (Middlebury's float format, the pixel flow u, v), flow.png (the usual colour wheel: hue
// = direction, saturation = magnitude), scene_flow.pfm (3-channel Portable Float Map, metres) and
// scene_flow.png (x, y, z mapped from [-range, range] to red, green, blue).
#pragma once

#include <opencv2/core.hpp>
#include <string>

#include "sims/render/flow.h"
#include "sims/render/renderer.h"

namespace segnav::sim::render {

cv::Mat rgb_image(const Frame& frame);          // CV_8UC3 in BGR order, ready for imwrite/imencode
cv::Mat depth_mm_image(const Frame& frame);     // CV_16UC1
cv::Mat semantic_image(const Frame& frame);     // CV_8UC3 BGR, categories in the mpcat40 palette
cv::Mat instance_image(const Frame& frame);     // CV_16UC1
cv::Mat normal_image(const Frame& frame);       // CV_8UC3 BGR

// Flow images, black where the flow is not defined (FlowField::valid). `max_pixels`: the magnitude
// shown fully saturated (0: the largest valid one); `range_m`: the scene flow shown at full scale.
cv::Mat optical_flow_image(const FlowField& flow, float max_pixels = 0.f);  // CV_8UC3 BGR
cv::Mat scene_flow_image(const FlowField& flow, float range_m = 1.f);      // CV_8UC3 BGR

// Writes every buffer the frame has into `directory` (created if missing); returns the paths.
std::vector<std::string> write_frame_images(const Frame& frame, const std::string& directory);
// flow.flo, flow.png, scene_flow.pfm and scene_flow.png into `directory`; returns the paths.
std::vector<std::string> write_flow_images(const FlowField& flow, const std::string& directory);

}  // namespace segnav::sim::render
