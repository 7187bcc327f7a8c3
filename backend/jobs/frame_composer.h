// Composes the live view of one environment into the JPEG streams the dashboard shows:
// rgb, depth (colour-mapped), goal_mask (ground-truth goal mask tinted over the RGB) and the
// top-down trajectory map. Runs in the worker, so the server only relays bytes.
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

class FrameComposer {
 public:
  explicit FrameComposer(int jpeg_quality = 80) : quality_(jpeg_quality) {}
  std::vector<ComposedFrame> compose(sim::env::Environment& env);
  // Composes `env` and sends every stream to the job's viewers, with the episode in the header.
  void stream(JobContext& job, sim::env::Environment& env);

 private:
  ComposedFrame encode(const std::string& stream, const cv::Mat& bgr) const;
  int quality_;
  std::map<const sim::env::SceneAssets*, std::unique_ptr<sim::nav::TopDownMap>> maps_;
  cv::Mat scratch_;
};

}  // namespace segnav::backend::jobs
