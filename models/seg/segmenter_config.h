// The single-frame segmenter's configuration: a Mask2Former-style network (ResNet backbone, FPN
// pixel decoder, masked-attention transformer decoder over learnable queries) scaled down to train
// on a CPU at 64-128 px, and its training schedule. Plain data with every default here; JSON in and
// out, an unknown key or a wrong type is an error naming the field. Torch-free.
#pragma once

#include <cstdint>
#include <nlohmann/json.hpp>
#include <string>

namespace segnav {
template <class S>
class FieldTable;
}

namespace segnav::models::seg {

// Semantic classes: mpcat40 ids 1..40 are classes 0..39; class 40 is Mask2Former's "no object".
// Pixels of void (0) and unlabeled (41) carry no target.
inline constexpr int kSemanticClasses = 40;

struct SegmenterModelConfig {
  int resolution = 64;          // frames are resized to resolution x resolution
  int backbone_depth = 18;      // ResNet-18 | 34 | 50
  int backbone_width = 24;      // channels of the first stage (ResNet: 64); stages double it
  // 4: ResNet's stem (stride-2 conv + max-pool), so the pyramid is 1/4..1/32 as in Mask2Former.
  // 2: no max-pool, for 64 px frames: a 1/4 map of a 64 px frame would be 16x16, too coarse
  // for small objects; stride 2 gives the cell sizes of a 128 px frame at stride 4.
  int stem_stride = 2;
  int pixel_dim = 64;           // pixel decoder (FPN) channels
  int mask_dim = 64;            // per-pixel embedding the mask head dots with query embeddings
  int hidden_dim = 64;          // transformer decoder width
  int heads = 4;
  int ffn_dim = 256;
  int decoder_layers = 6;       // each cycles over the 1/32, 1/16, 1/8 maps (Mask2Former: 9)
  int queries = 24;             // Mask2Former: 100 for ADE20K's 150 classes

  void validate() const;
};

struct SegmenterLossConfig {
  // Mask2Former: matching and loss weights class 2, mask BCE 5, Dice 5; no-object weight 0.1.
  float class_weight = 2.f;
  float mask_weight = 5.f;
  float dice_weight = 5.f;
  float no_object_weight = 0.1f;
  int points = 1024;                    // points per mask for matching and for the mask losses
  float oversample_ratio = 3.f;         // Mask2Former: importance sampling over 3x candidates,
  float importance_sample_ratio = 0.75f;  // 75% of the points where the prediction is least certain
  bool deep_supervision = true;         // a loss after every decoder layer
};

struct SegmenterTrainConfig {
  std::string dataset = "data/segmentation/train";  // `segnav dataset segmentation` output
  std::string val_dataset;      // optional: mIoU on it every eval_every steps
  int batch = 16;
  long long steps = 20000;      // optimiser steps
  float lr = 4e-4f;             // AdamW (Mask2Former: 1e-4 with a pretrained backbone)
  float weight_decay = 0.05f;   // Mask2Former
  float lr_end_fraction = 0.05f;  // linear decay to lr * this at the last step (after warmup)
  int warmup_steps = 200;
  float max_grad_norm = 1.f;
  bool flip = true;             // random horizontal flips
  std::uint64_t seed = 0;
  int checkpoint_every = 500;   // steps
  int eval_every = 1000;        // steps (with val_dataset)
  int eval_frames = 512;        // frames of val_dataset used for the periodic mIoU
  int log_every = 20;
};

struct SegmenterConfig {
  SegmenterModelConfig model;
  SegmenterLossConfig loss;
  SegmenterTrainConfig train;

  void validate() const;
  nlohmann::json to_json() const;
  static SegmenterConfig from_json(const nlohmann::json& json);  // throws segnav::Error
  static SegmenterConfig load(const std::string& path);          // names the file in errors
};

// The field tables (sims/core/fields.h) of the network and loss sections, which SegDT's config
// embeds as model.segmenter and loss.seg.
const FieldTable<SegmenterModelConfig>& segmenter_model_fields();
const FieldTable<SegmenterLossConfig>& segmenter_loss_fields();

}  // namespace segnav::models::seg
