// Writing rendered frames as images (OpenCV): rgb.png, depth.png (16-bit millimetres),
// semantic.png (mpcat40 palette), instance.png (16-bit, instance index + 1, 0 = nothing),
// normals.png (world-frame normal n mapped to (n + 1) / 2).
#pragma once

#include <opencv2/core.hpp>
#include <string>

#include "sims/render/renderer.h"

namespace segnav::sim::render {

cv::Mat rgb_image(const Frame& frame);          // CV_8UC3 in BGR order, ready for imwrite/imencode
cv::Mat depth_mm_image(const Frame& frame);     // CV_16UC1
cv::Mat semantic_image(const Frame& frame);     // CV_8UC3 BGR, categories in the mpcat40 palette
cv::Mat instance_image(const Frame& frame);     // CV_16UC1
cv::Mat normal_image(const Frame& frame);       // CV_8UC3 BGR

// Writes every buffer the frame has into `directory` (created if missing); returns the paths.
std::vector<std::string> write_frame_images(const Frame& frame, const std::string& directory);

}  // namespace segnav::sim::render
