// Composes the live view of one environment into the JPEG streams the dashboard shows:
// rgb, depth (colour-mapped), goal_mask (ground-truth goal mask tinted over the RGB), the
// top-down trajectory map and, when an agent or a segmenter predicts goal masks, predicted_mask
// (SegDT's) and baseline_mask (the single-frame segmenter's), tinted over the RGB with the IoU
// against the ground truth in the header. Runs in the worker, so the
// server only relays bytes.
#pragma once

#include <map>
#include <memory>
#include <string>
#include <vector>

#include "sims/env/environment.h"
#include "sims/nav/top_down_map.h"

namespace segnav::backend::jobs {

struct ComposedFrame {
  std::string stream;
  int width, height;
  std::vector<unsigned char> jpeg;
};

class JobContext;

// A predicted goal mask (H x W, 1 = goal) to stream, with its IoU to the ground truth (-1: none).
struct StreamedMask {
  const std::vector<std::uint8_t>* mask = nullptr;
  double iou = -1;
};

class FrameComposer {
 public:
  explicit FrameComposer(int jpeg_quality = 80) : quality_(jpeg_quality) {}
  std::vector<ComposedFrame> compose(sim::env::Environment& env);
  // Composes `env` and sends every stream to the job's viewers, with the episode in the header.
  // `predicted` (SegDT's) and `baseline` (the single-frame segmenter's) masks, when given, go as
  // the predicted_mask and baseline_mask streams with their IoU in the header.
  void stream(JobContext& job, sim::env::Environment& env, StreamedMask predicted = {}, StreamedMask baseline = {});
  static inline const cv::Scalar kGroundTruthTint{0, 240, 0}, kBaselineTint{200, 0, 200},  // BGR: green, magenta,
      kPredictedTint{0, 170, 255};                                                         // orange
  // A mask tinted over an RGB frame (H x W x 3 bytes), as a BGR image; no mask: the frame itself.
  static cv::Mat mask_overlay(const std::uint8_t* rgb, const std::uint8_t* mask, int width, int height,
                              const cv::Scalar& tint_bgr);
  ComposedFrame encode(const std::string& stream, const cv::Mat& bgr) const;

 private:
  int quality_;
  std::map<const sim::env::SceneAssets*, std::unique_ptr<sim::nav::TopDownMap>> maps_;
  cv::Mat scratch_;
};

}  // namespace segnav::backend::jobs
