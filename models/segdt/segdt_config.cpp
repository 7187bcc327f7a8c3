#include "models/segdt/segdt_config.h"

#include "sims/core/config_file.h"
#include "sims/core/fields.h"
#include "sims/core/check.h"

namespace segnav::models::segdt {
namespace {

const FieldTable<SegDTModelConfig>& model_fields() {
  static const FieldTable<SegDTModelConfig> table = [] {
    FieldTable<SegDTModelConfig> t;
    t.add("d_model", &SegDTModelConfig::d_model)
        .add("layers", &SegDTModelConfig::layers)
        .add("heads", &SegDTModelConfig::heads)
        .add("ffn_dim", &SegDTModelConfig::ffn_dim)
        .add("context_steps", &SegDTModelConfig::context_steps)
        .add("max_timestep", &SegDTModelConfig::max_timestep)
        .add("image_grid", &SegDTModelConfig::image_grid)
        .add("queries", &SegDTModelConfig::queries)
        .add("query_path", &SegDTModelConfig::query_path)
        .add("mask_statistics", &SegDTModelConfig::mask_statistics)
        .add("depth_channels", &SegDTModelConfig::depth_channels)
        .add("mask_channels", &SegDTModelConfig::mask_channels)
        .add("head_hidden", &SegDTModelConfig::head_hidden)
        .add("num_actions", &SegDTModelConfig::num_actions)
        .add("max_depth", &SegDTModelConfig::max_depth)
        .section("segmenter", &SegDTModelConfig::segmenter, seg::segmenter_model_fields());
    return t;
  }();
  return table;
}

const FieldTable<SegDTLossConfig>& loss_fields() {
  static const FieldTable<SegDTLossConfig> table = [] {
    FieldTable<SegDTLossConfig> t;
    t.add("segmentation_weight", &SegDTLossConfig::segmentation_weight)
        .add("action_weight", &SegDTLossConfig::action_weight)
        .add("value_weight", &SegDTLossConfig::value_weight)
        .add("seg_frames", &SegDTLossConfig::seg_frames)
        .section("seg", &SegDTLossConfig::seg, seg::segmenter_loss_fields());
    return t;
  }();
  return table;
}

const FieldTable<SegDTTrainConfig>& train_fields() {
  static const FieldTable<SegDTTrainConfig> table = [] {
    FieldTable<SegDTTrainConfig> t;
    t.add("dataset", &SegDTTrainConfig::dataset)
        .add("val_dataset", &SegDTTrainConfig::val_dataset)
        .add("segmenter", &SegDTTrainConfig::segmenter)
        .add("batch", &SegDTTrainConfig::batch)
        .add("steps", &SegDTTrainConfig::steps)
        .add("lr", &SegDTTrainConfig::lr)
        .add("beta1", &SegDTTrainConfig::beta1)
        .add("beta2", &SegDTTrainConfig::beta2)
        .add("weight_decay", &SegDTTrainConfig::weight_decay)
        .add("lr_end_fraction", &SegDTTrainConfig::lr_end_fraction)
        .add("warmup_steps", &SegDTTrainConfig::warmup_steps)
        .add("decoder_lr_scale", &SegDTTrainConfig::decoder_lr_scale)
        .add("max_grad_norm", &SegDTTrainConfig::max_grad_norm)
        .add("ground_truth_mask_fraction", &SegDTTrainConfig::ground_truth_mask_fraction)
        .add("group_by_length", &SegDTTrainConfig::group_by_length)
        .add("seed", &SegDTTrainConfig::seed)
        .add("checkpoint_every", &SegDTTrainConfig::checkpoint_every)
        .add("eval_every", &SegDTTrainConfig::eval_every)
        .add("eval_episodes", &SegDTTrainConfig::eval_episodes)
        .add("log_every", &SegDTTrainConfig::log_every);
    return t;
  }();
  return table;
}

const FieldTable<SegDTOnlineConfig>& online_fields() {
  static const FieldTable<SegDTOnlineConfig> table = [] {
    FieldTable<SegDTOnlineConfig> t;
    t.add("init", &SegDTOnlineConfig::init)
        .add("teacher", &SegDTOnlineConfig::teacher)
        .add("scenes", &SegDTOnlineConfig::scenes)
        .add("envs", &SegDTOnlineConfig::envs)
        .add("rollout_steps", &SegDTOnlineConfig::rollout_steps)
        .add("scene_rotation", &SegDTOnlineConfig::scene_rotation)
        .add("updates", &SegDTOnlineConfig::updates)
        .add("epochs", &SegDTOnlineConfig::epochs)
        .add("batch", &SegDTOnlineConfig::batch)
        .add("lr", &SegDTOnlineConfig::lr)
        .add("rnn_lr", &SegDTOnlineConfig::rnn_lr)
        .add("ppo_weight", &SegDTOnlineConfig::ppo_weight)
        .add("gamma", &SegDTOnlineConfig::gamma)
        .add("tau", &SegDTOnlineConfig::tau)
        .add("clip", &SegDTOnlineConfig::clip)
        .add("entropy_coef", &SegDTOnlineConfig::entropy_coef)
        .add("segdt_acts", &SegDTOnlineConfig::segdt_acts)
        .add("seed", &SegDTOnlineConfig::seed)
        .add("checkpoint_every", &SegDTOnlineConfig::checkpoint_every)
        .add("log_every", &SegDTOnlineConfig::log_every);
    return t;
  }();
  return table;
}

}  // namespace

void SegDTModelConfig::validate() const {
  SEGNAV_CHECK(d_model >= 8 && heads >= 1 && d_model % heads == 0, "model.d_model must be >= 8 and a multiple of model.heads");
  SEGNAV_CHECK(layers >= 1 && ffn_dim >= 8, "model.layers >= 1, model.ffn_dim >= 8");
  SEGNAV_CHECK(context_steps >= 1 && max_timestep >= 1, "model.context_steps and model.max_timestep must be >= 1");
  SEGNAV_CHECK(image_grid >= 0 && queries >= 1, "model.image_grid must be >= 0 (0: the whole coarsest map), model.queries >= 1");
  SEGNAV_CHECK(query_path == "decoder_input" || query_path == "offset",
               "model.query_path is \"decoder_input\" or \"offset\", not \"" + query_path + "\"");
  SEGNAV_CHECK(depth_channels >= 4 && mask_channels >= 4 && head_hidden >= 4, "model encoder and head widths must be >= 4");
  SEGNAV_CHECK(num_actions >= 2 && num_actions <= 6, "model.num_actions: 2..6");
  SEGNAV_CHECK(max_depth > 0, "model.max_depth must be positive");
  segmenter.validate();
}

int SegDTModelConfig::image_side() const {
  if (image_grid > 0) return image_grid;
  // Each stride-2 layer (padded) rounds up: the stem (conv, plus max-pool at stem_stride 4), then
  // the three downsampling stages.
  int side = segmenter.resolution;
  const int halvings = (segmenter.stem_stride == 4 ? 2 : 1) + 3;
  for (int i = 0; i < halvings; ++i) side = (side + 1) / 2;
  return side;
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

namespace {

const FieldTable<SegDTConfig>& config_fields() {
  static const FieldTable<SegDTConfig> table = [] {
    FieldTable<SegDTConfig> t;
    t.section("model", &SegDTConfig::model, model_fields())
        .section("loss", &SegDTConfig::loss, loss_fields())
        .section("train", &SegDTConfig::train, train_fields())
        .section("online", &SegDTConfig::online, online_fields());
    return t;
  }();
  return table;
}

}  // namespace

nlohmann::json SegDTConfig::to_json() const { return config_fields().write(*this); }

SegDTConfig SegDTConfig::from_json(const nlohmann::json& json) {
  SegDTConfig c;
  config_fields().read(json, c, "");
  c.validate();
  return c;
}

SegDTConfig SegDTConfig::from_checkpoint(const nlohmann::json& json) {
  // Keys added after files were shipped, with the values those files were trained with.
  static const std::pair<const char*, std::pair<const char*, nlohmann::json>> kLegacy[] = {
      {"model", {"query_path", "offset"}}, {"model", {"mask_statistics", true}}, {"train", {"group_by_length", false}}};
  auto upgraded = json;
  for (const auto& [section, entry] : kLegacy) {
    if (!upgraded.is_object() || !upgraded.contains(section) || !upgraded[section].is_object()) continue;
    auto& part = upgraded[section];
    if (!part.contains(entry.first)) part[entry.first] = entry.second;
  }
  return from_json(upgraded);
}

SegDTConfig SegDTConfig::load(const std::string& path) { return load_config_file<SegDTConfig>(path, "SegDT"); }

}  // namespace segnav::models::segdt
