#include "backend/media/episode_video.h"

#include <algorithm>
#include <cstdio>
#include <opencv2/imgproc.hpp>

#include "backend/jobs/frame_composer.h"
#include "backend/jobs/job_episodes.h"
#include "backend/media/mask_runs.h"
#include "sims/core/check.h"
#include "sims/core/text.h"
#include "sims/nav/actions.h"

namespace segnav::backend::media {
namespace {

constexpr int kDefaultPanelWidth = 256;

int even(int v) { return v - v % 2; }

std::string fixed(double v, int decimals) {
  char buffer[32];
  std::snprintf(buffer, sizeof buffer, "%.*f", decimals, v);
  return buffer;
}

// A label in a dark band at the top left of `image`.
void label(cv::Mat& image, const std::string& text) {
  const double scale = std::max(0.35, image.cols / 640.0);
  int baseline = 0;
  const auto size = cv::getTextSize(text, cv::FONT_HERSHEY_SIMPLEX, scale, 1, &baseline);
  const cv::Rect band(0, 0, std::min(image.cols, size.width + 8), std::min(image.rows, size.height + baseline + 6));
  cv::Mat roi = image(band);
  roi *= 0.35;
  cv::putText(image, text, {4, size.height + 3}, cv::FONT_HERSHEY_SIMPLEX, scale, {255, 255, 255}, 1, cv::LINE_AA);
}

// `image` scaled to fit `size` without changing its aspect, centred on black.
cv::Mat letterboxed(const cv::Mat& image, cv::Size size) {
  const double s = std::min(static_cast<double>(size.width) / image.cols, static_cast<double>(size.height) / image.rows);
  cv::Mat scaled;
  cv::resize(image, scaled, {std::max(1, static_cast<int>(image.cols * s)), std::max(1, static_cast<int>(image.rows * s))}, 0,
             0, s < 1 ? cv::INTER_AREA : cv::INTER_LINEAR);
  cv::Mat out(size, CV_8UC3, cv::Scalar(0, 0, 0));
  scaled.copyTo(out(cv::Rect((size.width - scaled.cols) / 2, (size.height - scaled.rows) / 2, scaled.cols, scaled.rows)));
  return out;
}

cv::Mat upscaled(const cv::Mat& image, cv::Size size) {
  cv::Mat out;
  cv::resize(image, out, size, 0, 0, cv::INTER_NEAREST);  // the agent's pixels, shown as they were
  return out;
}

}  // namespace

const std::vector<std::string>& video_panels() {
  static const std::vector<std::string> panels = {"rgb", "depth", "goal_mask", "predicted_mask", "baseline_mask", "map"};
  return panels;
}

std::vector<std::string> parse_video_layout(const std::string& list) {
  const auto layout = split_list(list);
  for (const auto& name : layout)
    SEGNAV_CHECK(std::find(video_panels().begin(), video_panels().end(), name) != video_panels().end(),
                 "unknown video panel '" + name + "'; the panels are " + joined(video_panels()));
  SEGNAV_CHECK(!layout.empty(), "a video layout needs at least one panel of " + joined(video_panels()));
  return layout;
}

std::vector<std::string> default_video_layout(const nlohmann::json& trajectory) {
  std::vector<std::string> layout = {"rgb", "goal_mask"};
  if (trajectory.contains("predicted_mask")) layout.push_back("predicted_mask");
  if (trajectory.contains("baseline_mask")) layout.push_back("baseline_mask");
  layout.push_back("map");
  return layout;
}

EpisodeVideo::EpisodeVideo(ReplayRenderer& renderer, nlohmann::json job_config, nlohmann::json trajectory,
                           EpisodeVideoOptions options)
    : renderer_(renderer), job_config_(std::move(job_config)), trajectory_(std::move(trajectory)),
      layout_(options.layout.empty() ? default_video_layout(trajectory_) : options.layout) {
  SEGNAV_CHECK(trajectory_.contains("poses") && !trajectory_["poses"].empty(), "the trajectory has no steps to show");
  for (const auto& [panel, key, what] : {std::tuple{"predicted_mask", "predicted_mask", "SegDT's predicted masks"},
                                         std::tuple{"baseline_mask", "baseline_mask", "the single-frame segmenter's masks"}})
    if (std::find(layout_.begin(), layout_.end(), panel) != layout_.end())
      SEGNAV_CHECK(trajectory_.contains(key) && trajectory_[key].size() == trajectory_["poses"].size(),
                   std::string("panel ") + panel + ": episode " + trajectory_.value("episode_id", std::string("?")) +
                       " stored no " + what + " (its eval ran without them); choose from " + joined(default_video_layout(trajectory_)) +
                       ", depth");
  const auto task = jobs::job_task_config(job_config_);
  observation_ = {task.camera.width, task.camera.height};
  far_m_ = task.camera.far_m;
  const int panel_width = even(options.width > 0 ? options.width / static_cast<int>(layout_.size()) : kDefaultPanelWidth);
  SEGNAV_CHECK(panel_width >= 32, "a video " + std::to_string(options.width) + " pixels wide leaves its " +
                                      std::to_string(layout_.size()) + " panels under 32 pixels each");
  panel_ = {panel_width, std::max(2, even(panel_width * observation_.height / observation_.width))};
  caption_height_ = std::max(20, even(panel_width / 8));
}

int EpisodeVideo::frames() const { return static_cast<int>(trajectory_["poses"].size()); }

std::string EpisodeVideo::caption(int step) const {
  const auto& actions = trajectory_.value("actions", nlohmann::json::array());
  std::string action;
  if (static_cast<std::size_t>(step) < actions.size() && actions[static_cast<std::size_t>(step)].get<int>() >= 0)
    action = sim::nav::action_name(static_cast<sim::nav::Action>(actions[static_cast<std::size_t>(step)].get<int>()));
  std::string text = "episode " + trajectory_.value("episode_id", std::string("?")) + " | " +
                     trajectory_.value("scene_id", std::string("?")) + " | find " +
                     trajectory_.value("goal_category", std::string("?")) + " | step " + std::to_string(step + 1) + "/" +
                     std::to_string(frames()) + (action.empty() ? "" : " | " + action);
  if (step == frames() - 1 && trajectory_.contains("success")) {
    text += trajectory_["success"].get<bool>() ? " | success" : " | failed";
    if (trajectory_.contains("spl")) text += " | SPL " + fixed(trajectory_["spl"].get<double>(), 2);
  }
  return text;
}

cv::Mat EpisodeVideo::mask_panel(const char* key, const sim::render::Frame& f, int step, const cv::Scalar& tint) {
  const auto mask = mask_from_runs(trajectory_[key][static_cast<std::size_t>(step)],
                                   static_cast<std::size_t>(f.width) * static_cast<std::size_t>(f.height));
  return jobs::FrameComposer::mask_overlay(f.rgb.data(), mask.data(), f.width, f.height, tint);
}

cv::Mat EpisodeVideo::frame(int step) {
  SEGNAV_CHECK(step >= 0 && step < frames(), "step " + std::to_string(step) + " is outside the episode's 0.." +
                                                 std::to_string(frames()) + " (exclusive)");
  std::uint32_t outputs = sim::render::kOutputRgb;
  for (const auto& p : layout_) {
    if (p == "depth") outputs |= sim::render::kOutputDepth;
    if (p == "goal_mask") outputs |= sim::render::kOutputCategory;
  }
  sim::render::Frame f;
  renderer_.frame(job_config_, trajectory_, step, outputs, f);
  const auto iou_at = [&](const char* key) {
    const auto& values = trajectory_.value(key, nlohmann::json::array());
    const double v = static_cast<std::size_t>(step) < values.size() ? values[static_cast<std::size_t>(step)].get<double>() : -1;
    return v >= 0 ? "IoU " + fixed(v, 2) : std::string("IoU -");
  };
  const auto size = this->size();
  cv::Mat out(size, CV_8UC3, cv::Scalar(20, 20, 20));
  for (std::size_t i = 0; i < layout_.size(); ++i) {
    const auto& p = layout_[i];
    cv::Mat panel;
    std::string name;
    if (p == "rgb") {
      cv::Mat rgb(f.height, f.width, CV_8UC3, f.rgb.data()), bgr;
      cv::cvtColor(rgb, bgr, cv::COLOR_RGB2BGR);
      panel = upscaled(bgr, panel_);
      name = "RGB";
    } else if (p == "depth") {
      cv::Mat bgr;
      cv::cvtColor(depth_image(f, far_m_), bgr, cv::COLOR_GRAY2BGR);
      panel = upscaled(bgr, panel_);
      name = "depth";
    } else if (p == "goal_mask") {
      const auto mask = goal_pixels(f, trajectory_);
      panel = upscaled(jobs::FrameComposer::mask_overlay(f.rgb.data(), mask.data(), f.width, f.height,
                                                         jobs::FrameComposer::kGroundTruthTint), panel_);
      name = "goal (ground truth)";
    } else if (p == "predicted_mask") {
      panel = upscaled(mask_panel("predicted_mask", f, step, jobs::FrameComposer::kPredictedTint), panel_);
      name = "SegDT " + iou_at("predicted_iou");
    } else if (p == "baseline_mask") {
      panel = upscaled(mask_panel("baseline_mask", f, step, jobs::FrameComposer::kBaselineTint), panel_);
      name = "single-frame " + iou_at("baseline_iou");
    } else {
      panel = letterboxed(renderer_.map(job_config_, trajectory_, step), panel_);
      name = "map";
    }
    label(panel, name);
    panel.copyTo(out(panel_rect(i)));
  }
  const std::string text = caption(step);
  double scale = std::max(0.35, caption_height_ / 40.0);
  int baseline = 0;
  const int text_width = cv::getTextSize(text, cv::FONT_HERSHEY_SIMPLEX, scale, 1, &baseline).width;
  if (text_width > size.width - 12) scale *= static_cast<double>(size.width - 12) / text_width;
  cv::putText(out, text, {6, panel_.height + caption_height_ * 2 / 3}, cv::FONT_HERSHEY_SIMPLEX, scale,
              {235, 235, 235}, 1, cv::LINE_AA);
  return out;
}

int write_episode_video(ReplayRenderer& renderer, const nlohmann::json& job_config, const nlohmann::json& trajectory,
                        const std::string& out, const EpisodeVideoOptions& options,
                        const std::function<void(int, int)>& progress) {
  EpisodeVideo video(renderer, job_config, trajectory, options);
  VideoFile file(out, video.size(), options.fps, options.codec);
  for (int step = 0; step < video.frames(); ++step) {
    file.add(video.frame(step));
    if (progress) progress(step + 1, video.frames());
  }
  file.close();
  return file.frames();
}

}  // namespace segnav::backend::media
