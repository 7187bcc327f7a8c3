// Replaying a stored episode: the frames of one step of a job's trajectory (store::Store::trajectory),
// rendered again from the stored camera pose with the job's own task camera and scenes. The last
// scenes used stay loaded, so scrubbing through an episode (or writing its video) renders only. The
// server's replay panel and the episode videos (episode_video.h) both use it: a scene's first
// frame loads it, and its first map builds its navigation grid (a few hundred milliseconds once).
#pragma once

#include <list>
#include <memory>
#include <nlohmann/json.hpp>
#include <opencv2/core.hpp>
#include <string>
#include <vector>

#include "sims/nav/nav_grid.h"
#include "sims/nav/top_down_map.h"
#include "sims/render/renderer.h"

namespace segnav::backend::media {

// A depth frame as one 8-bit channel, black at the camera up to white at `far_m`.
cv::Mat depth_image(const sim::render::Frame& frame, float far_m);
// The trajectory's goal category's pixels of a frame rendered with kOutputCategory (1 = goal).
std::vector<std::uint8_t> goal_pixels(const sim::render::Frame& frame, const nlohmann::json& trajectory);

class ReplayRenderer {
 public:
  explicit ReplayRenderer(std::string data_dir) : data_dir_(std::move(data_dir)) {}

  // JPEG of `sensor` at `step` of `trajectory`, a trajectory of the job with config `job_config`:
  // rgb, goal_mask or depth as the agent saw them, or map: the scene's top-down map with the path
  // up to the step and the agent's pose (PNG for the map).
  // Throws segnav::Error saying what is wrong (a step out of range, an unknown sensor).
  std::vector<unsigned char> render(const nlohmann::json& job_config, const nlohmann::json& trajectory, int step,
                                    const std::string& sensor);
  // The same as an image: BGR for rgb and map, one channel for goal_mask (255 = goal) and depth.
  cv::Mat image(const nlohmann::json& job_config, const nlohmann::json& trajectory, int step, const std::string& sensor);
  // The renderer's frame at `step` with `outputs` (sim::render::kOutput* bits).
  void frame(const nlohmann::json& job_config, const nlohmann::json& trajectory, int step, std::uint32_t outputs,
             sim::render::Frame& frame);
  // The top-down map (BGR) with the path up to `step` and the agent's pose.
  cv::Mat map(const nlohmann::json& job_config, const nlohmann::json& trajectory, int step);

 private:
  struct Loaded {
    std::string key;
    std::unique_ptr<sim::Scene> scene;
    std::unique_ptr<sim::render::Renderer> renderer;
    std::unique_ptr<sim::nav::NavGrid> grid;  // built on the first map asked for
    std::unique_ptr<sim::nav::TopDownMap> map;
  };
  Loaded& scene_for(const nlohmann::json& job_config, const std::string& scene_id);

  std::string data_dir_;
  std::list<Loaded> cache_;  // most recent first
};

}  // namespace segnav::backend::media
