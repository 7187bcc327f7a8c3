#include "models/segdt/segdt_config.h"

#include "models/core/config_reader.h"
#include "sims/core/check.h"

namespace segnav::models::segdt {
namespace {

template <typename F>
void visit_model(SegDTModelConfig& m, F&& f) {
  f("d_model", m.d_model);
  f("layers", m.layers);
  f("heads", m.heads);
  f("ffn_dim", m.ffn_dim);
  f("context_steps", m.context_steps);
  f("max_timestep", m.max_timestep);
  f("image_grid", m.image_grid);
  f("queries", m.queries);
  f("depth_channels", m.depth_channels);
  f("mask_channels", m.mask_channels);
  f("head_hidden", m.head_hidden);
  f("num_actions", m.num_actions);
  f("max_depth", m.max_depth);
}

template <typename F>
void visit_loss(SegDTLossConfig& l, F&& f) {
  f("segmentation_weight", l.segmentation_weight);
  f("action_weight", l.action_weight);
  f("value_weight", l.value_weight);
  f("seg_frames", l.seg_frames);
}

template <typename F>
void visit_train(SegDTTrainConfig& t, F&& f) {
  f("dataset", t.dataset);
  f("val_dataset", t.val_dataset);
  f("segmenter", t.segmenter);
  f("batch", t.batch);
  f("steps", t.steps);
  f("lr", t.lr);
  f("beta1", t.beta1);
  f("beta2", t.beta2);
  f("weight_decay", t.weight_decay);
  f("lr_end_fraction", t.lr_end_fraction);
  f("warmup_steps", t.warmup_steps);
  f("decoder_lr_scale", t.decoder_lr_scale);
  f("max_grad_norm", t.max_grad_norm);
  f("ground_truth_mask_fraction", t.ground_truth_mask_fraction);
  f("seed", t.seed);
  f("checkpoint_every", t.checkpoint_every);
  f("eval_every", t.eval_every);
  f("eval_episodes", t.eval_episodes);
  f("log_every", t.log_every);
}

template <typename F>
void visit_online(SegDTOnlineConfig& o, F&& f) {
  f("init", o.init);
  f("teacher", o.teacher);
  f("scenes", o.scenes);
  f("envs", o.envs);
  f("rollout_steps", o.rollout_steps);
  f("scene_rotation", o.scene_rotation);
  f("updates", o.updates);
  f("epochs", o.epochs);
  f("batch", o.batch);
  f("lr", o.lr);
  f("rnn_lr", o.rnn_lr);
  f("ppo_weight", o.ppo_weight);
  f("gamma", o.gamma);
  f("tau", o.tau);
  f("clip", o.clip);
  f("entropy_coef", o.entropy_coef);
  f("segdt_acts", o.segdt_acts);
  f("seed", o.seed);
  f("checkpoint_every", o.checkpoint_every);
  f("log_every", o.log_every);
}

}  // namespace

void SegDTModelConfig::validate() const {
  SEGNAV_CHECK(d_model >= 8 && heads >= 1 && d_model % heads == 0, "model.d_model must be >= 8 and a multiple of model.heads");
  SEGNAV_CHECK(layers >= 1 && ffn_dim >= 8, "model.layers >= 1, model.ffn_dim >= 8");
  SEGNAV_CHECK(context_steps >= 1 && max_timestep >= 1, "model.context_steps and model.max_timestep must be >= 1");
  SEGNAV_CHECK(image_grid >= 1 && queries >= 1, "model.image_grid and model.queries must be >= 1");
  SEGNAV_CHECK(depth_channels >= 4 && mask_channels >= 4 && head_hidden >= 4, "model encoder and head widths must be >= 4");
  SEGNAV_CHECK(num_actions >= 2 && num_actions <= 6, "model.num_actions: 2..6");
  SEGNAV_CHECK(max_depth > 0, "model.max_depth must be positive");
  segmenter.validate();
}

void SegDTConfig::validate() const {
  model.validate();
  SEGNAV_CHECK(loss.segmentation_weight >= 0 && loss.action_weight >= 0 && loss.value_weight >= 0,
               "loss weights must not be negative");
  SEGNAV_CHECK(loss.seg_frames >= 1, "loss.seg_frames must be >= 1");
  const auto& t = train;
  SEGNAV_CHECK(t.batch >= 1 && t.steps >= 1 && t.lr > 0, "train.batch, train.steps and train.lr must be positive");
  SEGNAV_CHECK(t.beta1 >= 0 && t.beta1 < 1 && t.beta2 >= 0 && t.beta2 < 1, "train.beta1 and train.beta2 in [0, 1)");
  SEGNAV_CHECK(t.lr_end_fraction >= 0 && t.lr_end_fraction <= 1, "train.lr_end_fraction in [0, 1]");
  SEGNAV_CHECK(t.decoder_lr_scale >= 0, "train.decoder_lr_scale must not be negative");
  SEGNAV_CHECK(t.ground_truth_mask_fraction >= 0 && t.ground_truth_mask_fraction <= 1,
               "train.ground_truth_mask_fraction in [0, 1]");
  SEGNAV_CHECK(t.warmup_steps >= 0 && t.checkpoint_every >= 1 && t.eval_every >= 1 && t.log_every >= 1 &&
                   t.eval_episodes >= 1,
               "train.warmup_steps >= 0; checkpoint_every, eval_every, eval_episodes, log_every >= 1");
  const auto& o = online;
  SEGNAV_CHECK(o.envs >= 1 && o.rollout_steps >= 1 && o.updates >= 1 && o.epochs >= 1 && o.batch >= 1,
               "online.envs, online.rollout_steps, online.updates, online.epochs and online.batch must be >= 1");
  SEGNAV_CHECK(o.scene_rotation >= 0, "online.scene_rotation must not be negative");
  SEGNAV_CHECK(o.lr > 0 && o.rnn_lr >= 0 && o.ppo_weight >= 0 && o.entropy_coef >= 0,
               "online.lr must be positive; online.rnn_lr, online.ppo_weight and online.entropy_coef not negative");
  SEGNAV_CHECK(o.gamma > 0 && o.gamma <= 1 && o.tau >= 0 && o.tau <= 1 && o.clip > 0,
               "online.gamma in (0, 1], online.tau in [0, 1], online.clip positive");
  SEGNAV_CHECK(o.segdt_acts >= 0 && o.segdt_acts <= 1, "online.segdt_acts in [0, 1]");
  SEGNAV_CHECK(o.checkpoint_every >= 1 && o.log_every >= 1, "online.checkpoint_every and online.log_every must be >= 1");
}

nlohmann::json SegDTConfig::to_json() const {
  nlohmann::json m, l, t, o;
  auto copy = *this;
  visit_model(copy.model, [&](const char* k, auto& v) { m[k] = v; });
  m["segmenter"] = seg::SegmenterConfig{model.segmenter, {}, {}}.to_json()["model"];
  visit_loss(copy.loss, [&](const char* k, auto& v) { l[k] = v; });
  l["seg"] = seg::SegmenterConfig{{}, loss.seg, {}}.to_json()["loss"];
  visit_train(copy.train, [&](const char* k, auto& v) { t[k] = v; });
  visit_online(copy.online, [&](const char* k, auto& v) { o[k] = v; });
  return {{"model", m}, {"loss", l}, {"train", t}, {"online", o}};
}

SegDTConfig SegDTConfig::from_json(const nlohmann::json& json) {
  SegDTConfig c;
  core::Reader top(json, "config");
  auto section = [&](const char* name, auto&& visit) {
    if (const auto* j = top.child(name)) {
      core::Reader r(*j, name);
      visit(r);
      r.finish();
    }
  };
  section("model", [&](core::Reader& r) {
    visit_model(c.model, r);
    if (const auto* s = r.child("segmenter")) c.model.segmenter = seg::SegmenterConfig::from_json({{"model", *s}}).model;
  });
  section("loss", [&](core::Reader& r) {
    visit_loss(c.loss, r);
    if (const auto* s = r.child("seg")) c.loss.seg = seg::SegmenterConfig::from_json({{"loss", *s}}).loss;
  });
  section("train", [&](core::Reader& r) { visit_train(c.train, r); });
  section("online", [&](core::Reader& r) { visit_online(c.online, r); });
  top.finish();
  c.validate();
  return c;
}

SegDTConfig SegDTConfig::load(const std::string& path) { return core::load_config_file<SegDTConfig>(path, "SegDT"); }

}  // namespace segnav::models::segdt
