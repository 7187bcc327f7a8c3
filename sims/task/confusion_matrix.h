// Per-pixel segmentation metrics over the mpcat40 categories: a confusion matrix, IoU per
// category, mIoU over the goal categories and over all, pixel accuracy.
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>
#include <nlohmann/json.hpp>
#include <vector>

namespace segnav::sim::task {

// Pixel counts of (truth, predicted) over ids 0..40. Truth void (0) is skipped, and so is truth
// unlabeled (41), so raw renderer categories may be passed; a prediction of void on a labelled
// pixel is a miss. IoU = TP / (TP + FP + FN).
class ConfusionMatrix {
 public:
  static constexpr int kClasses = 41;

  // Throws segnav::Error on a predicted id above 40 or a truth id above 41.
  void add(const std::uint8_t* predicted, const std::uint8_t* truth, std::size_t n);
  void merge(const ConfusionMatrix& other);

  long long count(int truth, int predicted) const { return counts_[index(truth, predicted)]; }
  long long truth_pixels(int category) const;  // labelled pixels whose truth is `category`
  // NaN for void and for a category absent from both truth and prediction.
  double iou(int category) const;
  // Mean IoU over the listed categories that appear in the truth; NaN if none does.
  double mean_iou(const std::vector<int>& categories) const;
  double pixel_accuracy() const;  // over labelled pixels; NaN when there are none
  // {"miou_goal", "miou_all" (categories 1..40), "per_category": {name: iou or null},
  //  "pixel_accuracy", "pixels"}; NaN is written as null.
  nlohmann::json to_json() const;

 private:
  static std::size_t index(int truth, int predicted) {
    return static_cast<std::size_t>(truth) * kClasses + static_cast<std::size_t>(predicted);
  }
  std::array<long long, kClasses * kClasses> counts_{};
};

// 95 % intervals of mIoU (goal categories and all) from resampling clusters (the frames of one
// scene each) with replacement: {"miou_goal": {"mean", "low", "high"}, "miou_all": {...},
// "clusters": n}. The mean is the pooled matrix's mIoU.
nlohmann::json bootstrap_miou(const std::vector<ConfusionMatrix>& clusters);

}  // namespace segnav::sim::task
