// Training, inference, evaluation and benchmarking of the single-frame segmenter. Training reads a
// `segnav dataset segmentation` folder into memory, fits the colour-only classifier (the sanity
// floor, kept in the checkpoint) and runs AdamW on the Mask2Former loss with warmup and linear
// decay, writing atomic checkpoints. Inference maps RGB frames of any size to mpcat40 maps.
// Torch-free interface.
#pragma once

#include <functional>
#include <memory>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "models/seg/segmenter_config.h"
#include "sims/dataset/colour_classifier.h"
#include "sims/dataset/segmentation_data.h"

namespace segnav::models::seg {

inline constexpr const char* kSegmenterModel = "segmenter";

struct SegmenterTrainOptions {
  SegmenterConfig config;
  bool config_given = true;   // false with resume: continue with the checkpoint's config
  std::string out_dir;        // latest.pt (every checkpoint_every steps and at the end); empty: none
  std::string resume;
  std::string device = "cpu";
  long long max_steps = -1;   // stop after this many steps of this run (tests, bench)
};

struct SegmenterProgress {
  long long step = 0, total_steps = 0;
  double loss = 0, class_loss = 0, mask_loss = 0, dice = 0;  // last step (last decoder layer's terms)
  double loss_average = 0;    // over the last log_every steps
  double learning_rate = 0;
  double images_per_s = 0, elapsed_s = 0, eta_s = 0;
  nlohmann::json validation;  // the last periodic evaluation on val_dataset (null before)
  nlohmann::json to_json() const;
};

struct SegmenterHooks {
  std::function<void(const SegmenterProgress&)> on_progress;  // every log_every steps
  std::function<bool()> should_stop;                           // checked every step
  std::function<void(const std::string& path, const SegmenterProgress&)> on_checkpoint;  // after each write
};

struct SegmenterTrainResult {
  long long step = 0;
  double seconds = 0;
  std::string checkpoint;
  SegmenterProgress last;
};

SegmenterTrainResult train_segmenter(const SegmenterTrainOptions& options, const SegmenterHooks& hooks = {});

// A trained segmenter for inference (eval mode, no gradients).
class Segmenter {
 public:
  // Throws segnav::Error for a file that is not a segmenter checkpoint.
  static std::shared_ptr<Segmenter> load(const std::string& checkpoint, const std::string& device = "cpu");
  ~Segmenter();

  // n RGB frames (n x height x width x 3) -> n x height x width mpcat40 ids (1..40). Frames are
  // resized to the model's resolution and the masks back to height x width.
  std::vector<std::uint8_t> predict(const std::uint8_t* rgb, int n, int height, int width);
  const SegmenterConfig& config() const;
  // The colour-only classifier fitted on the training set (unfitted for older files).
  const sim::dataset::ColourClassifier& colour_classifier() const;
  const std::string& checkpoint() const;
  const nlohmann::json& training_metrics() const;

  struct State;
  explicit Segmenter(std::unique_ptr<State> state);

 private:
  std::unique_ptr<State> state_;
};

// Writes the parameters, config, metrics and colour classifier of `checkpoint` without the
// optimiser state (a third of the size): the file for inference and for the repository. It
// cannot be resumed from.
void export_segmenter(const std::string& checkpoint, const std::string& out);

// mIoU of the segmenter and of its colour-only classifier on the same frames:
// {"segmenter": ConfusionMatrix json, "colour_baseline": ..., "frames", "seconds", "ms_per_frame"}.
// on_frame sees every frame with its predicted map (H x W); progress follows every batch.
using PredictedFrameHook = std::function<void(const sim::dataset::SegFrame& frame, const std::uint8_t* predicted)>;
nlohmann::json evaluate_segmenter(Segmenter& segmenter, const std::vector<sim::dataset::SegFrame>& frames,
                                  int batch = 32, const std::function<void(int done, int total)>& progress = {},
                                  const PredictedFrameHook& on_frame = {});

// One-frame inference latency and training images/s of a config at its resolution.
nlohmann::json bench_segmenter(const SegmenterConfig& config, int threads, int inference_frames, int train_steps);

}  // namespace segnav::models::seg
