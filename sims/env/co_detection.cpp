#include "sims/env/co_detection.h"

#include <mutex>
#include <optional>
#include <random>
#include <unordered_map>

#include "sims/core/check.h"
#include "sims/core/thread_pool.h"
#include "sims/nav/path_finder.h"

namespace segnav::sim::env {

std::vector<int> detections_in_frame(const render::Frame& frame, const Scene& scene, int min_pixels) {
  SEGNAV_CHECK(!frame.instance.empty(), "detections need the frame's instance buffer (kOutputInstance)");
  std::unordered_map<std::int32_t, int> pixels;
  for (auto id : frame.instance)
    if (id >= 0) ++pixels[id];
  std::vector<int> out(kCategoryCount, 0);
  for (const auto& [id, n] : pixels)
    if (n >= min_pixels) ++out[scene.instances[static_cast<std::size_t>(id)].category];
  return out;
}

std::vector<int> detections_in_category_map(const std::uint8_t* ids, int height, int width, int min_pixels) {
  std::vector<int> out(kCategoryCount, 0);
  const std::size_t n = static_cast<std::size_t>(height) * static_cast<std::size_t>(width);
  std::vector<char> seen(n, 0);
  std::vector<int> stack;
  for (std::size_t start = 0; start < n; ++start) {
    if (seen[start]) continue;
    const std::uint8_t category = ids[start];
    int pixels = 0;
    seen[start] = 1;
    stack.assign(1, static_cast<int>(start));
    while (!stack.empty()) {
      const int p = stack.back();
      stack.pop_back();
      ++pixels;
      const int x = p % width, y = p / width;
      const int next[4][2] = {{x - 1, y}, {x + 1, y}, {x, y - 1}, {x, y + 1}};
      for (const auto& q : next) {
        if (q[0] < 0 || q[0] >= width || q[1] < 0 || q[1] >= height) continue;
        const auto k = static_cast<std::size_t>(q[1] * width + q[0]);
        if (seen[k] || ids[k] != category) continue;
        seen[k] = 1;
        stack.push_back(static_cast<int>(k));
      }
    }
    if (pixels >= min_pixels && category < kCategoryCount) ++out[category];
  }
  return out;
}

nlohmann::json CoDetections::to_json() const {
  nlohmann::json names = nlohmann::json::array();
  for (int c = 0; c < kCategoryCount; ++c) names.push_back(category_info(static_cast<CategoryId>(c)).name);
  return {{"categories", names}, {"observations", observations}, {"co_detections", counts}};
}

CoDetections co_detections(const task::TaskConfig& task, const CoDetectionRequest& request) {
  SEGNAV_CHECK(request.frames_per_scene >= 1 && request.min_pixels >= 1,
               "co-detections: frames per scene and min pixels must be at least 1");
  const auto ids = scene_list(request.scenes, request.search.scene_dir);
  CoDetections total;
  total.counts.assign(kCategoryCount, std::vector<double>(kCategoryCount, 0.0));
  std::mutex mutex;
  ThreadPool pool(request.threads);
  pool.parallel_for(static_cast<int>(ids.size()), [&](int k, int) {
    const auto& id = ids[static_cast<std::size_t>(k)];
    std::optional<Scene> loaded;
    std::optional<nav::PathFinder> navigation;
    try {
      loaded.emplace(load_scene_by_id(id, request.search));
      navigation.emplace(*loaded, task.agent);
    } catch (const std::exception& e) {
      throw Error("co-detections: scene " + id + ": " + e.what());
    }
    const Scene& scene = *loaded;
    const nav::PathFinder& finder = *navigation;
    render::RendererConfig rc;
    rc.threads = 1;
    render::Renderer renderer(scene, rc);
    std::mt19937_64 rng(request.seed * 1000003 + static_cast<std::uint64_t>(k));
    std::uniform_real_distribution<float> yaw(-static_cast<float>(M_PI), static_cast<float>(M_PI));
    std::vector<std::vector<double>> counts(kCategoryCount, std::vector<double>(kCategoryCount, 0.0));
    render::Frame frame;
    for (int f = 0; f < request.frames_per_scene; ++f) {
      const Eigen::Vector3f p = finder.grid().random_navigable_point(rng, 0);
      renderer.render(task.camera, {p + Eigen::Vector3f(0, task.camera_height, 0), yaw(rng), 0.f},
                      render::kOutputInstance, frame);
      const auto seen = detections_in_frame(frame, scene, request.min_pixels);
      for (int i = 0; i < kCategoryCount; ++i) {
        if (!seen[static_cast<std::size_t>(i)]) continue;
        for (int j = 0; j < kCategoryCount; ++j)
          if (seen[static_cast<std::size_t>(j)]) counts[static_cast<std::size_t>(i)][static_cast<std::size_t>(j)] += 1;
      }
    }
    std::lock_guard<std::mutex> lock(mutex);
    total.observations += request.frames_per_scene;
    for (int i = 0; i < kCategoryCount; ++i)
      for (int j = 0; j < kCategoryCount; ++j)
        total.counts[static_cast<std::size_t>(i)][static_cast<std::size_t>(j)] += counts[static_cast<std::size_t>(i)][static_cast<std::size_t>(j)];
  });
  return total;
}

}  // namespace segnav::sim::env
