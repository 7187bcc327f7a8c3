#include "models/sac/sac_config.h"

#include "sims/core/config_file.h"
#include "sims/core/check.h"
#include "sims/core/fields.h"

namespace segnav::models::sac {

void SacModelConfig::validate() const {
  SEGNAV_CHECK(frame_stack >= 1 && frame_stack <= 16, "model.frame_stack: 1..16");
  SEGNAV_CHECK(base_channels >= 4 && groups >= 1, "model.base_channels >= 4 and model.groups >= 1");
  SEGNAV_CHECK(base_channels % std::min(groups, base_channels) == 0,
               "model.base_channels must be a multiple of model.groups (GroupNorm)");
  SEGNAV_CHECK(temporal_channels >= 1 && sensor_hidden >= 1 && fusion_dim >= 1 && head_hidden >= 1,
               "model sizes must be positive");
  SEGNAV_CHECK(log_std_min < log_std_max, "model.log_std_min must be below model.log_std_max");
}

void SacAlgoConfig::validate() const {
  SEGNAV_CHECK(batch_size <= replay_capacity, "sac.batch_size (" + std::to_string(batch_size) +
                                                  ") must not exceed sac.replay_capacity (" +
                                                  std::to_string(replay_capacity) + ")");
  SEGNAV_CHECK(learning_starts >= batch_size, "sac.learning_starts must be at least sac.batch_size");
  SEGNAV_CHECK(target_entropy <= 0, "sac.target_entropy: 0 (= -|A|) or negative");
}

void SacTrainConfig::validate() const {
  SEGNAV_CHECK(max_env_steps >= 0, "train.max_env_steps must not be negative");
}

sim::task::TaskConfig SacConfig::default_task() {
  auto t = sim::task::TaskConfig::pointgoal();
  t.continuous = true;
  t.camera.width = t.camera.height = 64;
  t.rgb = true;
  return t;
}

void SacConfig::validate() const {
  model.validate();
  sac.validate();
  train.validate();
  task.validate();
  SEGNAV_CHECK(task.kind == sim::task::TaskKind::kPointGoal && task.continuous,
               "task: SAC drives PointGoal with continuous (v, omega) control (task pointgoal, continuous true)");
  SEGNAV_CHECK(task.camera.width >= 16 && task.camera.height >= 16, "task: the camera needs at least 16 x 16 pixels");
}

namespace {

const FieldTable<SacModelConfig>& model_fields() {
  static const FieldTable<SacModelConfig> table = [] {
    FieldTable<SacModelConfig> t;
    t.add("frame_stack", &SacModelConfig::frame_stack, "frames (and sensor vectors) stacked per observation", {1, 16})
        .add("base_channels", &SacModelConfig::base_channels, "ResNet-9 stage widths c, 2c, 4c, 8c", {4, 256})
        .add("groups", &SacModelConfig::groups, "GroupNorm groups", {1, 64})
        .add("temporal_channels", &SacModelConfig::temporal_channels, "Conv1D channels over the stack", {1, 1024})
        .add("sensor_hidden", &SacModelConfig::sensor_hidden, "sensor MLP width", {1, 4096})
        .add("fusion_dim", &SacModelConfig::fusion_dim, "fusion MLP width: the encoder's output", {1, 4096})
        .add("head_hidden", &SacModelConfig::head_hidden, "actor and critic MLP width", {1, 4096})
        .add("log_std_min", &SacModelConfig::log_std_min, "actor log std, lower bound")
        .add("log_std_max", &SacModelConfig::log_std_max, "actor log std, upper bound");
    return t;
  }();
  return table;
}

const FieldTable<SacAlgoConfig>& algo_fields() {
  using R = FieldTable<SacAlgoConfig>::Range;
  static const FieldTable<SacAlgoConfig> table = [] {
    FieldTable<SacAlgoConfig> t;
    t.add("gamma", &SacAlgoConfig::gamma, "discount", R{0, 1})
        .add("tau", &SacAlgoConfig::tau, "Polyak rate of the targets", R{0, 1})
        .add("actor_lr", &SacAlgoConfig::actor_lr, "actor learning rate", R{0, 1})
        .add("critic_lr", &SacAlgoConfig::critic_lr, "critic (and encoder) learning rate", R{0, 1})
        .add("alpha_lr", &SacAlgoConfig::alpha_lr, "temperature learning rate", R{0, 1})
        .add("initial_alpha", &SacAlgoConfig::initial_alpha, "initial temperature", R{1e-6, 100})
        .add("target_entropy", &SacAlgoConfig::target_entropy, "target entropy (0: -|A|)")
        .add("batch_size", &SacAlgoConfig::batch_size, "transitions per update", R{1, 65536})
        .add("replay_capacity", &SacAlgoConfig::replay_capacity, "replay transitions", R{1, 1e9})
        .add("replay_memory_mb", &SacAlgoConfig::replay_memory_mb, "replay memory cap, MB", R{1, 1e7})
        .add("learning_starts", &SacAlgoConfig::learning_starts, "transitions before the first update", R{1, 1e9})
        .add("actor_every", &SacAlgoConfig::actor_every, "critic updates per actor update", R{1, 1000})
        .add("target_every", &SacAlgoConfig::target_every, "critic updates per target update", R{1, 1000})
        .add("augment_shift", &SacAlgoConfig::augment_shift, "random shift of the learner's frames, pixels (DrQ; 0: none)", R{0, 64});
    return t;
  }();
  return table;
}

const FieldTable<SacTrainConfig>& train_fields() {
  using R = FieldTable<SacTrainConfig>::Range;
  static const FieldTable<SacTrainConfig> table = [] {
    FieldTable<SacTrainConfig> t;
    t.add("workers", &SacTrainConfig::workers, "rollout worker processes", R{0, 256})
        .add("evaluators", &SacTrainConfig::evaluators, "evaluation agents", R{0, 16})
        .add("envs_per_worker", &SacTrainConfig::envs_per_worker, "environments per worker", R{1, 256})
        .add("chunk_steps", &SacTrainConfig::chunk_steps, "steps per environment in one message", R{1, 1024})
        .add("scenes", &SacTrainConfig::scenes, "training scenes")
        .add("scene_rotation_steps", &SacTrainConfig::scene_rotation_steps, "worker steps between scene changes (0: never)", R{0, 1e9})
        .add("eval_scenes", &SacTrainConfig::eval_scenes, "evaluation scenes")
        .add("eval_episodes_per_scene", &SacTrainConfig::eval_episodes_per_scene, "evaluation episodes per scene", R{1, 10000})
        .add("updates", &SacTrainConfig::updates, "learner updates", R{1, 1e12})
        .add("max_env_steps", &SacTrainConfig::max_env_steps, "stop after this many transitions (0: no limit)")
        .add("push_every", &SacTrainConfig::push_every, "updates between parameter pushes", R{1, 1e6})
        .add("log_every", &SacTrainConfig::log_every, "updates between progress rows", R{1, 1e6})
        .add("checkpoint_every", &SacTrainConfig::checkpoint_every, "updates between checkpoints", R{1, 1e9})
        .add("snapshot_every", &SacTrainConfig::snapshot_every, "updates between kept snapshots (0: none)", R{0, 1e9})
        .add("worker_threads", &SacTrainConfig::worker_threads, "torch threads per worker", R{1, 256})
        .add("client_steps_per_s", &SacTrainConfig::client_steps_per_s, "steps/s cap per worker and evaluator (0: none)", R{0, 1e6})
        .add("seed", &SacTrainConfig::seed, "seed")
        .add("timeout_s", &SacTrainConfig::timeout_s, "seconds of silence before a link counts as dead", R{1, 86400});
    return t;
  }();
  return table;
}

const FieldTable<SacConfig>& config_fields() {
  static const FieldTable<SacConfig> table = [] {
    FieldTable<SacConfig> t;
    t.section("model", &SacConfig::model, model_fields())
        .section("sac", &SacConfig::sac, algo_fields())
        .section("train", &SacConfig::train, train_fields())
        .custom(
            "task",
            [](SacConfig& c, const nlohmann::json& j, const std::string& where) {
              SEGNAV_CHECK(j.is_object(), where + ": expected an object, got " + j.dump());
              // Over SAC's task defaults (continuous PointGoal, 64 x 64 RGB), not the kind's.
              nlohmann::json task = SacConfig::default_task().to_json();
              task.update(j);
              try {
                c.task = sim::task::TaskConfig::from_json(task);
              } catch (const Error& e) {
                throw Error(where + ": " + e.what());
              }
            },
            [](const SacConfig& c) { return c.task.to_json(); });
    return t;
  }();
  return table;
}

}  // namespace

nlohmann::json SacConfig::to_json() const { return config_fields().write(*this); }

SacConfig SacConfig::from_json(const nlohmann::json& json) {
  SacConfig c;
  config_fields().read(json, c, "");
  c.validate();
  return c;
}

SacConfig SacConfig::load(const std::string& path) { return load_config_file<SacConfig>(path, "SAC"); }

nlohmann::json SacConfig::schema() { return config_fields().schema(SacConfig{}); }

}  // namespace segnav::models::sac
