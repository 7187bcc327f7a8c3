// The colour-only classifier: the sanity floor any learned segmenter must beat.
#pragma once

#include <cstddef>
#include <cstdint>
#include <nlohmann/json.hpp>
#include <vector>

#include "sims/dataset/segmentation_data.h"

namespace segnav::sim::dataset {

// The sanity floor: each pixel's category from its colour alone. RGB quantised to 5 bits per
// channel (32^3 bins), each bin labelled with the category seen most in it (ties: the lower id).
// A bin never seen takes the label of the nearest coarser bin that was (4 bits per channel,
// then 3, ... down to the whole colour space, i.e. the most common category).
class ColourClassifier {
 public:
  static constexpr int kBits = 5;
  static constexpr int kBins = 1 << (3 * kBits);

  // Throws segnav::Error when the dataset has no labelled pixel.
  void fit(const SegmentationDataset& data);
  bool fitted() const { return !labels_.empty(); }
  void predict(const std::uint8_t* rgb, std::size_t pixels, std::uint8_t* out) const;

  // {"format": "segnav-colour-classifier", "version": 1, "bits": 5, "labels": a string of 32768
  // characters, bin (r>>3)<<10 | (g>>3)<<5 | (b>>3) labelled char - '0'}.
  nlohmann::json to_json() const;
  static ColourClassifier from_json(const nlohmann::json& json);  // throws segnav::Error

 private:
  std::vector<std::uint8_t> labels_;  // kBins labels once fitted
};

}  // namespace segnav::sim::dataset
