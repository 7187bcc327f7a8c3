#include "models/lstde/lstde_config.h"

#include "sims/core/config_file.h"
#include "sims/core/check.h"
#include "sims/core/fields.h"

namespace segnav::models::lstde {

const char* setting_name(Setting s) {
  switch (s) {
    case Setting::kI: return "I";
    case Setting::kII: return "II";
    case Setting::kIII: return "III";
  }
  return "?";
}

Setting setting_from_name(const std::string& name) {
  for (auto s : {Setting::kI, Setting::kII, Setting::kIII})
    if (name == setting_name(s)) return s;
  throw Error("unknown setting '" + name + "': use I (fact model), II (separate counterfactual model) or III "
              "(S and G randomly masked)");
}

void LstdeModelConfig::validate() const {
  SEGNAV_CHECK(resolution >= 16 && resolution % 8 == 0, "model.resolution: a multiple of 8, at least 16");
  SEGNAV_CHECK(base_channels >= 4 && base_channels % 4 == 0, "model.base_channels: a multiple of 4");
  SEGNAV_CHECK(compress_channels >= 1 && visual_dim >= 1 && object_dim >= 1 && hidden_size >= 1,
               "model sizes must be positive");
  SEGNAV_CHECK(category_embedding >= 1 && action_embedding >= 1, "model embeddings must be positive");
  SEGNAV_CHECK(num_actions == 4 || num_actions == 6, "model.num_actions: 4 (no look up/down) or 6");
  SEGNAV_CHECK(max_depth > 0 && max_instances >= 1, "model.max_depth and model.max_instances must be positive");
}

sim::task::TaskConfig LstdeConfig::default_task() {
  auto t = sim::task::TaskConfig::objectnav();
  t.rgb = false;
  return t;
}

float LstdeConfig::training_mask_probability() const {
  switch (setting) {
    case Setting::kI: return 0.f;
    case Setting::kII: return 1.f;
    case Setting::kIII: return mask_probability;
  }
  return 0.f;
}

void LstdeConfig::validate() const {
  model.validate();
  train.validate();
  SEGNAV_CHECK(mask_probability >= 0 && mask_probability <= 1, "mask_probability: 0..1");
  SEGNAV_CHECK(layout_mask_probability >= 0 && layout_mask_probability <= 1, "layout_mask_probability: 0..1");
  SEGNAV_CHECK(prior_frames >= 1 && prior_smoothing > 0 && prior_strength >= 0,
               "prior_frames >= 1, prior_smoothing > 0 and prior_strength >= 0");
  SEGNAV_CHECK(teacher_cue_min_lift > 1, "teacher_cue_min_lift must be above 1 (a lift of 1 is no tie at all)");
  SEGNAV_CHECK(task.kind == sim::task::TaskKind::kObjectNav || task.kind == sim::task::TaskKind::kObjectGoal,
               "L-sTDE navigates to objects: task objectnav (or objectgoal)");
  task.validate();
}

namespace {

const FieldTable<LstdeModelConfig>& model_fields() {
  static const FieldTable<LstdeModelConfig> table = [] {
    FieldTable<LstdeModelConfig> t;
    t.add("resolution", &LstdeModelConfig::resolution)
        .add("base_channels", &LstdeModelConfig::base_channels)
        .add("compress_channels", &LstdeModelConfig::compress_channels)
        .add("visual_dim", &LstdeModelConfig::visual_dim)
        .add("object_dim", &LstdeModelConfig::object_dim)
        .add("hidden_size", &LstdeModelConfig::hidden_size)
        .add("category_embedding", &LstdeModelConfig::category_embedding)
        .add("action_embedding", &LstdeModelConfig::action_embedding)
        .add("num_actions", &LstdeModelConfig::num_actions)
        .add("max_depth", &LstdeModelConfig::max_depth)
        .add("layout_gating", &LstdeModelConfig::layout_gating)
        .add("layout_input", &LstdeModelConfig::layout_input)
        .add("experience_path", &LstdeModelConfig::experience_path)
        .add("layout_objects_only", &LstdeModelConfig::layout_objects_only)
        .add("max_instances", &LstdeModelConfig::max_instances);
    return t;
  }();
  return table;
}

const FieldTable<LstdeConfig>& config_fields() {
  static const FieldTable<LstdeConfig> table = [] {
    FieldTable<LstdeConfig> t;
    t.section("model", &LstdeConfig::model, model_fields())
        .custom(
            "setting",
            [](LstdeConfig& c, const nlohmann::json& j, const std::string& where) {
              SEGNAV_CHECK(j.is_string(), where + ": \"I\", \"II\" or \"III\"");
              c.setting = setting_from_name(j.get<std::string>());
            },
            [](const LstdeConfig& c) { return nlohmann::json(setting_name(c.setting)); })
        .add("mask_probability", &LstdeConfig::mask_probability)
        .add("layout_mask_probability", &LstdeConfig::layout_mask_probability)
        .add("prior", &LstdeConfig::prior)
        .add("prior_scenes", &LstdeConfig::prior_scenes)
        .add("prior_frames", &LstdeConfig::prior_frames)
        .add("prior_smoothing", &LstdeConfig::prior_smoothing)
        .add("prior_strength", &LstdeConfig::prior_strength)
        .add("teacher_cue_min_lift", &LstdeConfig::teacher_cue_min_lift)
        .custom(
            "prior_counts", [](LstdeConfig& c, const nlohmann::json& j, const std::string&) { c.prior_counts = j; },
            [](const LstdeConfig& c) { return c.prior_counts; })
        .section("train", &LstdeConfig::train, policy::train_schedule_fields())
        .custom(
            "task",
            [](LstdeConfig& c, const nlohmann::json& j, const std::string& where) {
              c.task = policy::read_task_section(j, where, "objectnav");
            },
            [](const LstdeConfig& c) { return c.task.to_json(); });
    return t;
  }();
  return table;
}

}  // namespace

nlohmann::json LstdeConfig::to_json() const { return config_fields().write(*this); }

LstdeConfig LstdeConfig::from_json(const nlohmann::json& json) {
  LstdeConfig c;
  config_fields().read(json, c, "");
  c.validate();
  return c;
}

LayoutPrior LstdeConfig::layout_prior() const {
  SEGNAV_CHECK(prior_counts.is_object(), "L-sTDE config: no layout prior counts (prior_counts)");
  return LayoutPrior::from_json(prior_counts, prior_smoothing, prior_strength);
}

std::vector<std::vector<float>> LstdeConfig::teacher_cues() const {
  SEGNAV_CHECK(prior_counts.is_object(), "L-sTDE config: no layout prior counts (prior_counts)");
  return layout_cues(prior_counts, teacher_cue_min_lift);
}

LstdeConfig LstdeConfig::load(const std::string& path) { return load_config_file<LstdeConfig>(path, "L-sTDE"); }

}  // namespace segnav::models::lstde
