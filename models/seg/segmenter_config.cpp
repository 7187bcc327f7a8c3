#include "models/seg/segmenter_config.h"

#include "sims/core/config_file.h"
#include "sims/core/fields.h"
#include "sims/core/check.h"

namespace segnav::models::seg {

const FieldTable<SegmenterModelConfig>& segmenter_model_fields() {
  static const FieldTable<SegmenterModelConfig> table = [] {
    FieldTable<SegmenterModelConfig> t;
    t.add("resolution", &SegmenterModelConfig::resolution)
        .add("backbone_depth", &SegmenterModelConfig::backbone_depth)
        .add("backbone_width", &SegmenterModelConfig::backbone_width)
        .add("stem_stride", &SegmenterModelConfig::stem_stride)
        .add("pixel_dim", &SegmenterModelConfig::pixel_dim)
        .add("mask_dim", &SegmenterModelConfig::mask_dim)
        .add("hidden_dim", &SegmenterModelConfig::hidden_dim)
        .add("heads", &SegmenterModelConfig::heads)
        .add("ffn_dim", &SegmenterModelConfig::ffn_dim)
        .add("decoder_layers", &SegmenterModelConfig::decoder_layers)
        .add("queries", &SegmenterModelConfig::queries);
    return t;
  }();
  return table;
}

const FieldTable<SegmenterLossConfig>& segmenter_loss_fields() {
  static const FieldTable<SegmenterLossConfig> table = [] {
    FieldTable<SegmenterLossConfig> t;
    t.add("class_weight", &SegmenterLossConfig::class_weight)
        .add("mask_weight", &SegmenterLossConfig::mask_weight)
        .add("dice_weight", &SegmenterLossConfig::dice_weight)
        .add("no_object_weight", &SegmenterLossConfig::no_object_weight)
        .add("points", &SegmenterLossConfig::points)
        .add("oversample_ratio", &SegmenterLossConfig::oversample_ratio)
        .add("importance_sample_ratio", &SegmenterLossConfig::importance_sample_ratio)
        .add("deep_supervision", &SegmenterLossConfig::deep_supervision);
    return t;
  }();
  return table;
}

namespace {

const FieldTable<SegmenterTrainConfig>& train_fields() {
  static const FieldTable<SegmenterTrainConfig> table = [] {
    FieldTable<SegmenterTrainConfig> t;
    t.add("dataset", &SegmenterTrainConfig::dataset)
        .add("val_dataset", &SegmenterTrainConfig::val_dataset)
        .add("batch", &SegmenterTrainConfig::batch)
        .add("steps", &SegmenterTrainConfig::steps)
        .add("lr", &SegmenterTrainConfig::lr)
        .add("weight_decay", &SegmenterTrainConfig::weight_decay)
        .add("lr_end_fraction", &SegmenterTrainConfig::lr_end_fraction)
        .add("warmup_steps", &SegmenterTrainConfig::warmup_steps)
        .add("max_grad_norm", &SegmenterTrainConfig::max_grad_norm)
        .add("flip", &SegmenterTrainConfig::flip)
        .add("seed", &SegmenterTrainConfig::seed)
        .add("checkpoint_every", &SegmenterTrainConfig::checkpoint_every)
        .add("eval_every", &SegmenterTrainConfig::eval_every)
        .add("eval_frames", &SegmenterTrainConfig::eval_frames)
        .add("log_every", &SegmenterTrainConfig::log_every);
    return t;
  }();
  return table;
}

}  // namespace

void SegmenterModelConfig::validate() const {
  SEGNAV_CHECK(backbone_depth == 18 || backbone_depth == 34 || backbone_depth == 50,
               "model.backbone_depth: 18, 34 or 50");
  SEGNAV_CHECK(stem_stride == 2 || stem_stride == 4, "model.stem_stride: 2 or 4");
  SEGNAV_CHECK(resolution % (stem_stride * 8) == 0 && resolution >= stem_stride * 16,
               "model.resolution: a multiple of 8 x stem_stride, at least 16 x stem_stride (the 1/32 map must be "
               "2x2 or larger)");
  SEGNAV_CHECK(pixel_dim % 8 == 0 && mask_dim % 8 == 0, "model.pixel_dim and model.mask_dim: multiples of 8 (GroupNorm of 8 groups)");
  SEGNAV_CHECK(backbone_width >= 8 && pixel_dim >= 8 && mask_dim >= 8 && ffn_dim >= 8, "model widths must be >= 8");
  SEGNAV_CHECK(heads >= 1 && hidden_dim % heads == 0 && hidden_dim % 4 == 0,
               "model.hidden_dim must be a multiple of model.heads and of 4");
  SEGNAV_CHECK(decoder_layers >= 1 && queries >= 1, "model.decoder_layers and model.queries must be >= 1");
}

void SegmenterConfig::validate() const {
  model.validate();
  SEGNAV_CHECK(loss.points >= 16, "loss.points must be >= 16");
  SEGNAV_CHECK(loss.oversample_ratio >= 1 && loss.importance_sample_ratio >= 0 && loss.importance_sample_ratio <= 1,
               "loss.oversample_ratio >= 1, loss.importance_sample_ratio in [0, 1]");
  SEGNAV_CHECK(loss.no_object_weight > 0, "loss.no_object_weight must be positive");
  const auto& t = train;
  SEGNAV_CHECK(t.batch >= 1 && t.steps >= 1 && t.lr > 0, "train.batch, train.steps and train.lr must be positive");
  SEGNAV_CHECK(t.lr_end_fraction >= 0 && t.lr_end_fraction <= 1, "train.lr_end_fraction in [0, 1]");
  SEGNAV_CHECK(t.warmup_steps >= 0 && t.checkpoint_every >= 1 && t.eval_every >= 1 && t.log_every >= 1 &&
                   t.eval_frames >= 1,
               "train.warmup_steps >= 0; checkpoint_every, eval_every, eval_frames, log_every >= 1");
}

namespace {

const FieldTable<SegmenterConfig>& config_fields() {
  static const FieldTable<SegmenterConfig> table = [] {
    FieldTable<SegmenterConfig> t;
    t.section("model", &SegmenterConfig::model, segmenter_model_fields())
        .section("loss", &SegmenterConfig::loss, segmenter_loss_fields())
        .section("train", &SegmenterConfig::train, train_fields());
    return t;
  }();
  return table;
}

}  // namespace

nlohmann::json SegmenterConfig::to_json() const { return config_fields().write(*this); }

SegmenterConfig SegmenterConfig::from_json(const nlohmann::json& json) {
  SegmenterConfig c;
  config_fields().read(json, c, "");
  c.validate();
  return c;
}

SegmenterConfig SegmenterConfig::load(const std::string& path) {
  return load_config_file<SegmenterConfig>(path, "segmenter");
}

}  // namespace segnav::models::seg
