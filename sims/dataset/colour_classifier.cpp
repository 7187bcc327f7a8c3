#include "sims/dataset/colour_classifier.h"

#include <string>

#include "sims/core/check.h"
#include "sims/scene/categories.h"

namespace segnav::sim::dataset {
namespace {

constexpr int kLabelCount = task::ConfusionMatrix::kClasses;  // semantic ids 0..40

int bin_of(const std::uint8_t* rgb) {
  constexpr int shift = 8 - ColourClassifier::kBits;
  return (rgb[0] >> shift) << (2 * ColourClassifier::kBits) | (rgb[1] >> shift) << ColourClassifier::kBits |
         (rgb[2] >> shift);
}

// The bin at `bits` per channel containing a full-resolution (kBits) bin.
int coarser_bin(int bin, int bits) {
  constexpr int k = ColourClassifier::kBits, mask = (1 << k) - 1;
  const int drop = k - bits;
  const int r = (bin >> (2 * k)) >> drop, g = ((bin >> k) & mask) >> drop, b = (bin & mask) >> drop;
  return (r << (2 * bits)) | (g << bits) | b;
}

// The most frequent category of one histogram row (1..40; ties: the lower id), 0 when empty.
std::uint8_t majority(const long long* row) {
  int best = 0;
  for (int c = 1; c < kLabelCount; ++c)
    if (row[c] > row[best]) best = c;
  return static_cast<std::uint8_t>(best);
}

}  // namespace

void ColourClassifier::fit(const SegmentationDataset& data) {
  // Histograms at every resolution kBits..0 (level b has 2^(3b) bins), so an empty bin can fall
  // back to the first coarser one that holds pixels.
  std::vector<std::vector<long long>> levels(kBits + 1);
  for (int b = 0; b <= kBits; ++b) levels[static_cast<std::size_t>(b)].assign((std::size_t{1} << (3 * b)) * kLabelCount, 0);
  auto& finest = levels[kBits];
  for (int i = 0; i < data.size(); ++i) {
    const auto& f = data.frame(i);
    for (std::size_t p = 0; p < f.semantic.size(); ++p)
      if (f.semantic[p] != category::kVoid) ++finest[static_cast<std::size_t>(bin_of(&f.rgb[3 * p])) * kLabelCount + f.semantic[p]];
  }
  for (int bin = 0; bin < kBins; ++bin)
    for (int b = 0; b < kBits; ++b) {
      auto* coarse = &levels[static_cast<std::size_t>(b)][static_cast<std::size_t>(coarser_bin(bin, b)) * kLabelCount];
      const auto* fine = &finest[static_cast<std::size_t>(bin) * kLabelCount];
      for (int c = 0; c < kLabelCount; ++c) coarse[c] += fine[c];
    }
  SEGNAV_CHECK(majority(levels[0].data()) != category::kVoid,
               "colour classifier: the dataset has no labelled (non-void) pixel to fit");
  labels_.assign(kBins, category::kVoid);
  for (int bin = 0; bin < kBins; ++bin)
    for (int b = kBits; b >= 0 && labels_[static_cast<std::size_t>(bin)] == category::kVoid; --b)
      labels_[static_cast<std::size_t>(bin)] =
          majority(&levels[static_cast<std::size_t>(b)][static_cast<std::size_t>(coarser_bin(bin, b)) * kLabelCount]);
}

void ColourClassifier::predict(const std::uint8_t* rgb, std::size_t pixels, std::uint8_t* out) const {
  SEGNAV_ASSERT(fitted());
  for (std::size_t p = 0; p < pixels; ++p) out[p] = labels_[static_cast<std::size_t>(bin_of(rgb + 3 * p))];
}

nlohmann::json ColourClassifier::to_json() const {
  SEGNAV_ASSERT(fitted());
  std::string labels(labels_.size(), '0');
  for (std::size_t i = 0; i < labels_.size(); ++i) labels[i] = static_cast<char>('0' + labels_[i]);
  return {{"format", "segnav-colour-classifier"}, {"version", 1}, {"bits", kBits}, {"labels", labels}};
}

ColourClassifier ColourClassifier::from_json(const nlohmann::json& json) {
  const std::string what = "colour classifier JSON";
  ColourClassifier out;
  try {
    SEGNAV_CHECK(json.is_object() && json.value("format", "") == "segnav-colour-classifier",
                 what + ": format must be segnav-colour-classifier");
    SEGNAV_CHECK(json.value("version", 0) == 1, what + ": version must be 1");
    SEGNAV_CHECK(json.value("bits", 0) == kBits, what + ": bits must be " + std::to_string(kBits));
    SEGNAV_CHECK(json.contains("labels") && json["labels"].is_string(), what + ": 'labels' must be a string");
    const auto& labels = json["labels"].get_ref<const std::string&>();
    SEGNAV_CHECK(labels.size() == static_cast<std::size_t>(kBins), what + ": 'labels' must have " +
                                                                       std::to_string(kBins) + " characters, has " +
                                                                       std::to_string(labels.size()));
    out.labels_.resize(labels.size());
    for (std::size_t i = 0; i < labels.size(); ++i) {
      const int c = labels[i] - '0';
      SEGNAV_CHECK(c >= 0 && c < kLabelCount, what + ": label " + std::to_string(i) + " is not a category 0..40");
      out.labels_[i] = static_cast<std::uint8_t>(c);
    }
  } catch (const nlohmann::json::exception& e) {
    throw Error(what + ": " + e.what());  // a field of the wrong type
  }
  return out;
}

}  // namespace segnav::sim::dataset
