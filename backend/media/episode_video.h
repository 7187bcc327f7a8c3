// An episode's video from its stored trajectory: every step rendered again from its pose, as the
// replay panel does, with the chosen panels side by side over a caption strip:
//   rgb             what the agent saw
//   depth           its depth image (near dark, far light)
//   goal_mask       the ground-truth goal mask tinted over the RGB
//   predicted_mask  SegDT's predicted goal mask over the RGB, with its IoU (stored by the eval)
//   baseline_mask   the single-frame segmenter's, with its IoU (stored by the eval)
//   map             the top-down map with the path so far and the agent's marker
// The caption reads the episode, scene, goal, step and action, and on the last frame the outcome
// and SPL. One frame per stored step, so a video has as many frames as the episode has steps.
#pragma once

#include <functional>
#include <nlohmann/json.hpp>
#include <opencv2/core.hpp>
#include <string>
#include <vector>

#include "backend/media/replay_renderer.h"
#include "backend/media/video_file.h"

namespace segnav::backend::media {

// The panel names, in the order above.
const std::vector<std::string>& video_panels();
// "rgb,map" as panels; throws segnav::Error naming an unknown panel and the choices.
std::vector<std::string> parse_video_layout(const std::string& list);
// rgb, goal_mask and map, with predicted_mask and baseline_mask when the trajectory stores them.
std::vector<std::string> default_video_layout(const nlohmann::json& trajectory);

struct EpisodeVideoOptions {
  std::vector<std::string> layout;  // empty: default_video_layout
  double fps = 10;
  int width = 0;      // of the whole video, pixels (0: 256 per panel); rounded down to even panels
  std::string codec;  // empty: the extension's first available (video_file.h)
};

class EpisodeVideo {
 public:
  // Throws segnav::Error when a panel needs what the trajectory did not store (say which), or the
  // width leaves a panel under 32 pixels.
  EpisodeVideo(ReplayRenderer& renderer, nlohmann::json job_config, nlohmann::json trajectory,
               EpisodeVideoOptions options);
  int frames() const;
  cv::Size size() const { return {panel_.width * static_cast<int>(layout_.size()), panel_.height + caption_height_}; }
  const std::vector<std::string>& layout() const { return layout_; }
  // The composed BGR frame of `step`.
  cv::Mat frame(int step);
  // Where panel `index` lies in a frame.
  cv::Rect panel_rect(std::size_t index) const { return {panel_.width * static_cast<int>(index), 0, panel_.width, panel_.height}; }
  // The caption of `step` (ASCII: OpenCV's fonts have no other glyphs).
  std::string caption(int step) const;

 private:
  cv::Mat mask_panel(const char* key, const sim::render::Frame& f, int step, const cv::Scalar& tint);

  ReplayRenderer& renderer_;
  nlohmann::json job_config_, trajectory_;
  std::vector<std::string> layout_;
  cv::Size observation_, panel_;
  float far_m_ = 0;  // the task camera's far plane: depth shown black to white up to it
  int caption_height_ = 0;
};

// Writes `trajectory`'s video to `out` (the extension picks the format); `progress` hears
// (frames written, frames in all). Returns the frames written.
int write_episode_video(ReplayRenderer& renderer, const nlohmann::json& job_config, const nlohmann::json& trajectory,
                        const std::string& out, const EpisodeVideoOptions& options,
                        const std::function<void(int, int)>& progress = {});

}  // namespace segnav::backend::media
