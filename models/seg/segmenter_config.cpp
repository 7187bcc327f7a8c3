#include "models/seg/segmenter_config.h"

#include "models/core/config_reader.h"
#include "sims/core/check.h"

namespace segnav::models::seg {
namespace {

template <typename F>
void visit_model(SegmenterModelConfig& m, F&& f) {
  f("resolution", m.resolution);
  f("backbone_depth", m.backbone_depth);
  f("backbone_width", m.backbone_width);
  f("stem_stride", m.stem_stride);
  f("pixel_dim", m.pixel_dim);
  f("mask_dim", m.mask_dim);
  f("hidden_dim", m.hidden_dim);
  f("heads", m.heads);
  f("ffn_dim", m.ffn_dim);
  f("decoder_layers", m.decoder_layers);
  f("queries", m.queries);
}

template <typename F>
void visit_loss(SegmenterLossConfig& l, F&& f) {
  f("class_weight", l.class_weight);
  f("mask_weight", l.mask_weight);
  f("dice_weight", l.dice_weight);
  f("no_object_weight", l.no_object_weight);
  f("points", l.points);
  f("oversample_ratio", l.oversample_ratio);
  f("importance_sample_ratio", l.importance_sample_ratio);
  f("deep_supervision", l.deep_supervision);
}

template <typename F>
void visit_train(SegmenterTrainConfig& t, F&& f) {
  f("dataset", t.dataset);
  f("val_dataset", t.val_dataset);
  f("batch", t.batch);
  f("steps", t.steps);
  f("lr", t.lr);
  f("weight_decay", t.weight_decay);
  f("lr_end_fraction", t.lr_end_fraction);
  f("warmup_steps", t.warmup_steps);
  f("max_grad_norm", t.max_grad_norm);
  f("flip", t.flip);
  f("seed", t.seed);
  f("checkpoint_every", t.checkpoint_every);
  f("eval_every", t.eval_every);
  f("eval_frames", t.eval_frames);
  f("log_every", t.log_every);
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

nlohmann::json SegmenterConfig::to_json() const {
  nlohmann::json m, l, t;
  auto copy = *this;
  visit_model(copy.model, [&](const char* k, auto& v) { m[k] = v; });
  visit_loss(copy.loss, [&](const char* k, auto& v) { l[k] = v; });
  visit_train(copy.train, [&](const char* k, auto& v) { t[k] = v; });
  return {{"model", m}, {"loss", l}, {"train", t}};
}

SegmenterConfig SegmenterConfig::from_json(const nlohmann::json& json) {
  SegmenterConfig c;
  core::Reader top(json, "config");
  auto section = [&](const char* name, auto&& visit) {
    if (const auto* j = top.child(name)) {
      core::Reader r(*j, name);
      visit(r);
      r.finish();
    }
  };
  section("model", [&](core::Reader& r) { visit_model(c.model, r); });
  section("loss", [&](core::Reader& r) { visit_loss(c.loss, r); });
  section("train", [&](core::Reader& r) { visit_train(c.train, r); });
  top.finish();
  c.validate();
  return c;
}

SegmenterConfig SegmenterConfig::load(const std::string& path) {
  return core::load_config_file<SegmenterConfig>(path, "segmenter");
}

}  // namespace segnav::models::seg
