// Private to sims/dataset: what the segmentation generator needs of the shard files.
#pragma once

#include <array>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "sims/dataset/segmentation_data.h"

namespace segnav::sim::dataset::detail {

inline constexpr int kLabelCount = task::ConfusionMatrix::kClasses;  // semantic ids 0..40

inline std::size_t pixels_of(int width, int height) {
  return static_cast<std::size_t>(width) * static_cast<std::size_t>(height);
}
void count_pixels(const SegFrame& frame, std::array<long long, kLabelCount>& counts);

// Buffers frames and writes full shards as they fill; index.json is written by finish().
class ShardWriter {
 public:
  ShardWriter(std::string dir, int width, int height, int frames_per_shard);
  void add(SegFrame frame);
  void finish(const std::string& scenes, float hfov_deg);

 private:
  void flush();

  std::string dir_;
  int width_, height_, per_shard_;
  std::vector<SegFrame> pending_;
  nlohmann::json shards_ = nlohmann::json::array();
  std::array<long long, kLabelCount> pixels_{};
  int count_ = 0;
};

}  // namespace segnav::sim::dataset::detail
