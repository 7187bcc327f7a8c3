#include "models/policy/goalreacher_config.h"

#include <algorithm>

#include "sims/core/config_file.h"
#include "sims/core/fields.h"
#include "sims/core/check.h"

namespace segnav::models::policy {
namespace {


const FieldTable<GoalReacherModelConfig>& model_fields() {
  static const FieldTable<GoalReacherModelConfig> table = [] {
    FieldTable<GoalReacherModelConfig> t;
    t.add("resolution", &GoalReacherModelConfig::resolution)
        .add("use_rgb", &GoalReacherModelConfig::use_rgb)
        .add("base_channels", &GoalReacherModelConfig::base_channels)
        .add("compress_channels", &GoalReacherModelConfig::compress_channels)
        .add("visual_dim", &GoalReacherModelConfig::visual_dim)
        .add("hidden_size", &GoalReacherModelConfig::hidden_size)
        .add("category_embedding", &GoalReacherModelConfig::category_embedding)
        .add("action_embedding", &GoalReacherModelConfig::action_embedding)
        .add("num_actions", &GoalReacherModelConfig::num_actions)
        .add("mask_features", &GoalReacherModelConfig::mask_features)
        .add("max_depth", &GoalReacherModelConfig::max_depth);
    return t;
  }();
  return table;
}

const FieldTable<PpoConfig>& ppo_fields() {
  static const FieldTable<PpoConfig> table = [] {
    FieldTable<PpoConfig> t;
    t.add("gamma", &PpoConfig::gamma)
        .add("tau", &PpoConfig::tau)
        .add("clip", &PpoConfig::clip)
        .add("value_coef", &PpoConfig::value_coef)
        .add("entropy_coef", &PpoConfig::entropy_coef)
        .add("lr", &PpoConfig::lr)
        .add("max_grad_norm", &PpoConfig::max_grad_norm)
        .add("epochs", &PpoConfig::epochs)
        .add("minibatches", &PpoConfig::minibatches);
    return t;
  }();
  return table;
}

}  // namespace

const FieldTable<TrainScheduleConfig>& train_schedule_fields() {
  static const FieldTable<TrainScheduleConfig> table = [] {
    FieldTable<TrainScheduleConfig> t;
    t.add("envs", &TrainScheduleConfig::envs)
        .add("rollout_steps", &TrainScheduleConfig::rollout_steps)
        .add("scenes", &TrainScheduleConfig::scenes)
        .add("scene_rotation", &TrainScheduleConfig::scene_rotation)
        .add("seed", &TrainScheduleConfig::seed)
        .add("threads", &TrainScheduleConfig::threads)
        .add("overlap", &TrainScheduleConfig::overlap)
        .add("teacher", &TrainScheduleConfig::teacher)
        .add("teacher_stop_distance", &TrainScheduleConfig::teacher_stop_distance)
        .add("dagger_steps", &TrainScheduleConfig::dagger_steps)
        .add("dagger_beta_start", &TrainScheduleConfig::dagger_beta_start)
        .add("dagger_beta_steps", &TrainScheduleConfig::dagger_beta_steps)
        .add("bc_lr", &TrainScheduleConfig::bc_lr)
        .add("bc_lr_end", &TrainScheduleConfig::bc_lr_end)
        .add("bc_lr_decay_start", &TrainScheduleConfig::bc_lr_decay_start)
        .add("bc_epochs", &TrainScheduleConfig::bc_epochs)
        .add("bc_minibatches", &TrainScheduleConfig::bc_minibatches)
        .add("bc_value_coef", &TrainScheduleConfig::bc_value_coef)
        .add("ppo_steps", &TrainScheduleConfig::ppo_steps)
        .add("checkpoint_every", &TrainScheduleConfig::checkpoint_every)
        .add("metrics_window", &TrainScheduleConfig::metrics_window)
        .section("ppo", &TrainScheduleConfig::ppo, ppo_fields());
    return t;
  }();
  return table;
}

void GoalReacherModelConfig::validate() const {
  SEGNAV_CHECK(resolution >= 16 && resolution % 8 == 0, "model.resolution: a multiple of 8, at least 16");
  SEGNAV_CHECK(base_channels >= 4 && base_channels % 4 == 0, "model.base_channels: a multiple of 4");
  SEGNAV_CHECK(compress_channels >= 1 && visual_dim >= 1 && hidden_size >= 1, "model sizes must be positive");
  SEGNAV_CHECK(category_embedding >= 1 && action_embedding >= 1, "model embeddings must be positive");
  SEGNAV_CHECK(num_actions == 4 || num_actions == 6, "model.num_actions: 4 (no look up/down) or 6");
  SEGNAV_CHECK(max_depth > 0, "model.max_depth must be positive");
}

void TrainScheduleConfig::validate() const {
  const auto& t = *this;
  SEGNAV_CHECK(t.teacher == "follower" || t.teacher == "explorer" || t.teacher == "layout_explorer" ||
                   t.teacher == "frontier_explorer",
               "train.teacher: \"follower\", \"explorer\", \"layout_explorer\" or \"frontier_explorer\", not \"" +
                   t.teacher + "\"");
  SEGNAV_CHECK(t.envs >= 1 && t.rollout_steps >= 1, "train.envs and train.rollout_steps must be positive");
  SEGNAV_CHECK(t.dagger_steps >= 0 && t.ppo_steps >= 0, "train.dagger_steps / ppo_steps must be >= 0");
  SEGNAV_CHECK(t.bc_minibatches >= 1 && t.bc_minibatches <= t.envs, "train.bc_minibatches: 1..envs");
  SEGNAV_CHECK(t.ppo.minibatches >= 1 && t.ppo.minibatches <= t.envs, "train.ppo.minibatches: 1..envs");
  SEGNAV_CHECK(t.bc_lr > 0 && t.bc_lr_decay_start >= 0 && t.bc_lr_decay_start <= t.dagger_steps,
               "train.bc_lr must be positive and bc_lr_decay_start within 0..dagger_steps");
  SEGNAV_CHECK(t.bc_epochs >= 1 && t.ppo.epochs >= 1, "train epochs must be at least 1");
  SEGNAV_CHECK(t.ppo.clip > 0 && t.ppo.gamma > 0 && t.ppo.gamma <= 1 && t.ppo.tau >= 0 && t.ppo.tau <= 1,
               "train.ppo: clip > 0, gamma in (0, 1], tau in [0, 1]");
  SEGNAV_CHECK(t.checkpoint_every >= 1 && t.metrics_window >= 1 && t.scene_rotation >= 0 && t.threads >= 1,
               "train.checkpoint_every, metrics_window, threads >= 1; scene_rotation >= 0");
}

void GoalReacherConfig::validate() const {
  model.validate();
  train.validate();
  SEGNAV_CHECK(!task.continuous, "GoalReacher needs a discrete-action task (objectgoal or objectnav)");
  task.validate();
}

sim::task::TaskConfig read_task_section(const nlohmann::json& j, const std::string& where, const char* default_kind) {
  auto task = j;
  if (task.is_object() && !task.contains("task")) task["task"] = default_kind;
  try {
    return sim::task::TaskConfig::from_json(task);
  } catch (const Error& e) {
    throw Error(where + ": " + e.what());
  }
}

double TrainScheduleConfig::bc_learning_rate(long long step) const {
  const auto& t = *this;
  if (t.bc_lr_end < 0 || step <= t.bc_lr_decay_start) return t.bc_lr;
  const double span = static_cast<double>(std::max(1LL, t.dagger_steps - t.bc_lr_decay_start));
  const double f = std::min(1.0, static_cast<double>(step - t.bc_lr_decay_start) / span);
  return t.bc_lr + f * (t.bc_lr_end - t.bc_lr);
}

namespace {

const FieldTable<GoalReacherConfig>& config_fields() {
  static const FieldTable<GoalReacherConfig> table = [] {
    FieldTable<GoalReacherConfig> t;
    t.section("model", &GoalReacherConfig::model, model_fields())
        .section("train", &GoalReacherConfig::train, train_schedule_fields())
        .custom(
            "task",
            [](GoalReacherConfig& c, const nlohmann::json& j, const std::string& where) {
              c.task = read_task_section(j, where, "objectgoal");
            },
            [](const GoalReacherConfig& c) { return c.task.to_json(); });
    return t;
  }();
  return table;
}

}  // namespace

nlohmann::json GoalReacherConfig::to_json() const { return config_fields().write(*this); }

GoalReacherConfig GoalReacherConfig::from_json(const nlohmann::json& json) {
  GoalReacherConfig c;
  config_fields().read(json, c, "");
  c.validate();
  return c;
}

GoalReacherConfig GoalReacherConfig::load(const std::string& path) {
  return load_config_file<GoalReacherConfig>(path, "GoalReacher");
}

}  // namespace segnav::models::policy
