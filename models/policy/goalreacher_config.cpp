#include "models/policy/goalreacher_config.h"

#include <algorithm>

#include "models/core/config_reader.h"
#include "sims/core/check.h"

namespace segnav::models::policy {
namespace {

using core::Reader;

template <typename F>
void visit_model(GoalReacherModelConfig& m, F&& f) {
  f("resolution", m.resolution);
  f("use_rgb", m.use_rgb);
  f("base_channels", m.base_channels);
  f("compress_channels", m.compress_channels);
  f("visual_dim", m.visual_dim);
  f("hidden_size", m.hidden_size);
  f("category_embedding", m.category_embedding);
  f("action_embedding", m.action_embedding);
  f("num_actions", m.num_actions);
  f("mask_features", m.mask_features);
  f("max_depth", m.max_depth);
}

template <typename F>
void visit_ppo(PpoConfig& p, F&& f) {
  f("gamma", p.gamma);
  f("tau", p.tau);
  f("clip", p.clip);
  f("value_coef", p.value_coef);
  f("entropy_coef", p.entropy_coef);
  f("lr", p.lr);
  f("max_grad_norm", p.max_grad_norm);
  f("epochs", p.epochs);
  f("minibatches", p.minibatches);
}

template <typename F>
void visit_train(TrainScheduleConfig& t, F&& f) {
  f("envs", t.envs);
  f("rollout_steps", t.rollout_steps);
  f("scenes", t.scenes);
  f("scene_rotation", t.scene_rotation);
  f("seed", t.seed);
  f("threads", t.threads);
  f("overlap", t.overlap);
  f("dagger_steps", t.dagger_steps);
  f("dagger_beta_start", t.dagger_beta_start);
  f("dagger_beta_steps", t.dagger_beta_steps);
  f("bc_lr", t.bc_lr);
  f("bc_lr_end", t.bc_lr_end);
  f("bc_lr_decay_start", t.bc_lr_decay_start);
  f("bc_epochs", t.bc_epochs);
  f("bc_minibatches", t.bc_minibatches);
  f("bc_value_coef", t.bc_value_coef);
  f("ppo_steps", t.ppo_steps);
  f("checkpoint_every", t.checkpoint_every);
  f("metrics_window", t.metrics_window);
}

}  // namespace

void GoalReacherModelConfig::validate() const {
  SEGNAV_CHECK(resolution >= 16 && resolution % 8 == 0, "model.resolution: a multiple of 8, at least 16");
  SEGNAV_CHECK(base_channels >= 4 && base_channels % 4 == 0, "model.base_channels: a multiple of 4");
  SEGNAV_CHECK(compress_channels >= 1 && visual_dim >= 1 && hidden_size >= 1, "model sizes must be positive");
  SEGNAV_CHECK(category_embedding >= 1 && action_embedding >= 1, "model embeddings must be positive");
  SEGNAV_CHECK(num_actions == 4 || num_actions == 6, "model.num_actions: 4 (no look up/down) or 6");
  SEGNAV_CHECK(max_depth > 0, "model.max_depth must be positive");
}

void GoalReacherConfig::validate() const {
  model.validate();
  const auto& t = train;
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
  SEGNAV_CHECK(!task.continuous, "GoalReacher needs a discrete-action task (objectgoal or objectnav)");
  task.validate();
}

double GoalReacherConfig::bc_learning_rate(long long step) const {
  const auto& t = train;
  if (t.bc_lr_end < 0 || step <= t.bc_lr_decay_start) return t.bc_lr;
  const double span = static_cast<double>(std::max(1LL, t.dagger_steps - t.bc_lr_decay_start));
  const double f = std::min(1.0, static_cast<double>(step - t.bc_lr_decay_start) / span);
  return t.bc_lr + f * (t.bc_lr_end - t.bc_lr);
}

nlohmann::json GoalReacherConfig::to_json() const {
  nlohmann::json m, t, p;
  auto copy = *this;
  visit_model(copy.model, [&](const char* k, auto& v) { m[k] = v; });
  visit_train(copy.train, [&](const char* k, auto& v) { t[k] = v; });
  visit_ppo(copy.train.ppo, [&](const char* k, auto& v) { p[k] = v; });
  t["ppo"] = p;
  return {{"model", m}, {"train", t}, {"task", task.to_json()}};
}

GoalReacherConfig GoalReacherConfig::from_json(const nlohmann::json& json) {
  GoalReacherConfig c;
  Reader top(json, "config");
  if (const auto* m = top.child("model")) {
    Reader r(*m, "model");
    visit_model(c.model, r);
    r.finish();
  }
  if (const auto* t = top.child("train")) {
    Reader r(*t, "train");
    visit_train(c.train, r);
    if (const auto* p = r.child("ppo")) {
      Reader rp(*p, "train.ppo");
      visit_ppo(c.train.ppo, rp);
      rp.finish();
    }
    r.finish();
  }
  if (const auto* task = top.child("task")) {
    auto tj = *task;
    if (!tj.contains("task")) tj["task"] = "objectgoal";
    try {
      c.task = sim::task::TaskConfig::from_json(tj);
    } catch (const Error& e) {
      throw Error(std::string("task: ") + e.what());
    }
  }
  top.finish();
  c.validate();
  return c;
}

GoalReacherConfig GoalReacherConfig::load(const std::string& path) {
  return core::load_config_file<GoalReacherConfig>(path, "GoalReacher");
}

}  // namespace segnav::models::policy
