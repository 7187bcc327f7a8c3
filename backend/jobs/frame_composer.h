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
#include "sims/env/sensors.h"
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
  // `sensor_streams`: image sensors (sensors.h specs) streamed besides rgb, depth, goal_mask and
  // the map, each as a stream of its own name: semantic and instance colour-coded, normal as RGB.
  explicit FrameComposer(int jpeg_quality = 80, std::vector<sim::env::SensorSpec> sensor_streams = {})
      : quality_(jpeg_quality), sensor_streams_(std::move(sensor_streams)) {}
  // A comma-separated list of image sensor names ("semantic, normal"); throws segnav::Error
  // naming an unknown or non-image sensor and the choices.
  static std::vector<std::string> sensor_streams_from(const std::string& list);
  // The environment's current reading of an image sensor as a BGR image for the live view
  // (`scratch` holds the raw reading).
  static cv::Mat sensor_image(const sim::env::SensorSpec& spec, const sim::env::Environment& env,
                              std::vector<std::uint8_t>& scratch);
  std::vector<ComposedFrame> compose(sim::env::Environment& env);
  // Places ringed on the map from now on (L-sTDE: where the layout prior expects the goal).
  void set_map_marks(std::vector<Eigen::Vector3f> places) { map_marks_ = std::move(places); }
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
  // A sensor reading (H x W x C of the sensor's type) as a BGR image.
  static cv::Mat visualise(const sim::env::SensorSpec& spec, const std::uint8_t* data, float far_m);

  std::vector<sim::env::SensorSpec> sensor_streams_;
  std::vector<std::uint8_t> reading_;
  std::map<const sim::env::SceneAssets*, std::unique_ptr<sim::nav::TopDownMap>> maps_;
  cv::Mat scratch_;
  std::vector<Eigen::Vector3f> map_marks_;
};

}  // namespace segnav::backend::jobs
