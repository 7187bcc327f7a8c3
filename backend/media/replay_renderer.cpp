#include "backend/media/replay_renderer.h"

#include <algorithm>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "backend/jobs/job_episodes.h"
#include "sims/core/check.h"
#include "sims/env/scene_library.h"

namespace segnav::backend::media {
namespace {
constexpr std::size_t kScenesKept = 2;

const nlohmann::json& pose_at(const nlohmann::json& trajectory, int step) {
  const auto& poses = trajectory.at("poses");
  SEGNAV_CHECK(step >= 0 && static_cast<std::size_t>(step) < poses.size(),
               "step " + std::to_string(step) + " is outside the episode's 0.." + std::to_string(poses.size()) +
                   " (exclusive)");
  return poses[static_cast<std::size_t>(step)];
}
}  // namespace

cv::Mat depth_image(const sim::render::Frame& frame, float far_m) {
  cv::Mat gray(frame.height, frame.width, CV_8UC1);
  for (std::size_t k = 0; k < frame.depth.size(); ++k)
    gray.data[k] = static_cast<unsigned char>(std::clamp(frame.depth[k] / far_m, 0.f, 1.f) * 255.f);
  return gray;
}

std::vector<std::uint8_t> goal_pixels(const sim::render::Frame& frame, const nlohmann::json& trajectory) {
  const auto goal = sim::category_from_name(trajectory.value("goal_category", std::string()));
  std::vector<std::uint8_t> mask(frame.category.size(), 0);
  if (goal)
    for (std::size_t k = 0; k < frame.category.size(); ++k) mask[k] = frame.category[k] == *goal;
  return mask;
}

ReplayRenderer::Loaded& ReplayRenderer::scene_for(const nlohmann::json& job_config, const std::string& scene_id) {
  const auto search = jobs::job_scene_search(job_config, data_dir_);
  const std::string key = scene_id + "|" + search.load.up + "|" + search.load.front;
  for (auto it = cache_.begin(); it != cache_.end(); ++it)
    if (it->key == key) {
      cache_.splice(cache_.begin(), cache_, it);
      return cache_.front();
    }
  Loaded loaded;
  loaded.key = key;
  loaded.scene = std::make_unique<sim::Scene>(sim::env::load_scene_by_id(scene_id, search));
  sim::render::RendererConfig config;
  config.threads = 1;
  loaded.renderer = std::make_unique<sim::render::Renderer>(*loaded.scene, config);
  cache_.push_front(std::move(loaded));
  if (cache_.size() > kScenesKept) cache_.pop_back();
  return cache_.front();
}

void ReplayRenderer::frame(const nlohmann::json& job_config, const nlohmann::json& trajectory, int step,
                           std::uint32_t outputs, sim::render::Frame& frame) {
  const auto& p = pose_at(trajectory, step);
  const auto task = jobs::job_task_config(job_config);
  sim::render::CameraPose pose;
  pose.position = {p[0].get<float>(), p[1].get<float>(), p[2].get<float>()};
  pose.yaw = p[3].get<float>();
  pose.pitch = p.size() > 4 ? p[4].get<float>() : 0.f;
  scene_for(job_config, trajectory.at("scene_id").get<std::string>()).renderer->render(task.camera, pose, outputs, frame);
}

cv::Mat ReplayRenderer::map(const nlohmann::json& job_config, const nlohmann::json& trajectory, int step) {
  const auto& p = pose_at(trajectory, step);
  const auto& poses = trajectory.at("poses");
  const auto task = jobs::job_task_config(job_config);
  auto& loaded = scene_for(job_config, trajectory.at("scene_id").get<std::string>());
  if (!loaded.map) {
    loaded.grid = std::make_unique<sim::nav::NavGrid>(*loaded.scene, task.agent);
    loaded.map = std::make_unique<sim::nav::TopDownMap>(*loaded.scene, *loaded.grid);
  }
  sim::nav::MapOverlay overlay;
  const auto floor = [&](const nlohmann::json& q) {
    return Eigen::Vector3f(q[0].get<float>(), q[1].get<float>() - task.camera_height, q[2].get<float>());
  };
  overlay.start = floor(poses[0]);
  for (int k = 0; k <= step; ++k) overlay.path_taken.push_back(floor(poses[static_cast<std::size_t>(k)]));
  overlay.agent_position = floor(p);
  overlay.agent_yaw = p[3].get<float>();
  return loaded.map->draw(overlay);
}

cv::Mat ReplayRenderer::image(const nlohmann::json& job_config, const nlohmann::json& trajectory, int step,
                              const std::string& sensor) {
  SEGNAV_CHECK(sensor == "rgb" || sensor == "goal_mask" || sensor == "depth" || sensor == "map",
               "sensor must be rgb, goal_mask, depth or map, not '" + sensor + "'");
  if (sensor == "map") return map(job_config, trajectory, step);
  sim::render::Frame f;
  const std::uint32_t outputs = sensor == "rgb" ? sim::render::kOutputRgb
                                : sensor == "depth" ? sim::render::kOutputDepth
                                                    : sim::render::kOutputCategory;
  frame(job_config, trajectory, step, outputs, f);
  cv::Mat image;
  if (sensor == "rgb") {
    cv::Mat rgb(f.height, f.width, CV_8UC3, f.rgb.data());
    cv::cvtColor(rgb, image, cv::COLOR_RGB2BGR);
  } else if (sensor == "depth") {
    image = depth_image(f, jobs::job_task_config(job_config).camera.far_m);
  } else {
    const auto goal = goal_pixels(f, trajectory);
    image = cv::Mat(f.height, f.width, CV_8UC1);
    for (std::size_t k = 0; k < goal.size(); ++k) image.data[k] = goal[k] ? 255 : 24;
  }
  return image;
}

std::vector<unsigned char> ReplayRenderer::render(const nlohmann::json& job_config, const nlohmann::json& trajectory,
                                                  int step, const std::string& sensor) {
  const cv::Mat picture = image(job_config, trajectory, step, sensor);
  std::vector<unsigned char> encoded;
  if (sensor == "map")
    cv::imencode(".png", picture, encoded);
  else
    cv::imencode(".jpg", picture, encoded, {cv::IMWRITE_JPEG_QUALITY, 90});
  return encoded;
}

}  // namespace segnav::backend::media
