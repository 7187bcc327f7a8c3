// Per-observation co-detections, the layout prior alpha* of L-sTDE (the L-sTDE paper, Sec. 3 and
// supplementary Alg. 1): over training scenes, which categories are seen together in one view (not
// per room). A category counts as detected in a frame when one of its instances covers at least
// `min_pixels` pixels; the counts are per category pair over all frames.
#pragma once

#include <cstdint>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "sims/env/scene_library.h"
#include "sims/render/renderer.h"
#include "sims/task/task_config.h"

namespace segnav::sim::env {

// The pixels an instance needs to count as detected (the `detections` sensor's threshold).
inline constexpr int kDetectionMinPixels = 16;

// Instances of each category (index = category id, kCategoryCount entries) with at least
// `min_pixels` pixels in the frame's instance buffer.
std::vector<int> detections_in_frame(const render::Frame& frame, const Scene& scene, int min_pixels);

// The same from a category map (H x W mpcat40 ids, a segmenter's prediction, which has no instance
// ids): each 4-connected region of one category with at least `min_pixels` pixels counts as one
// instance.
std::vector<int> detections_in_category_map(const std::uint8_t* ids, int height, int width, int min_pixels);

struct CoDetectionRequest {
  std::string scenes = "train:50";  // a scene list (scene_library.h)
  int frames_per_scene = 40;        // random navigable poses of the largest island, random yaw
  int min_pixels = kDetectionMinPixels;
  std::uint64_t seed = 0;
  int threads = 2;
  SceneSearch search;
};

struct CoDetections {
  long long observations = 0;
  std::vector<std::vector<double>> counts;  // [i][j]: frames with both i and j detected; [i][i]: with i
  nlohmann::json to_json() const;           // {"categories": [names], "observations", "co_detections", ...}
};

// Throws segnav::Error naming a scene that cannot be loaded or navigated.
CoDetections co_detections(const task::TaskConfig& task, const CoDetectionRequest& request);

}  // namespace segnav::sim::env
