// The door from a model family to the shared training loop (trainer.cpp): DAgger from the
// shortest-path follower, then PPO, DD-PPO ranks, overlap, checkpoints and hooks are the same for
// every recurrent policy; a family says what its network is, which sensors it reads, its schedule
// and task, and the config its checkpoints carry.
#pragma once

#include <functional>
#include <memory>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "models/policy/goalreacher_config.h"
#include "models/policy/policy.h"
#include "models/rl/trainer.h"

namespace segnav::models::rl {

struct PolicyFamily {
  std::string model;                   // the checkpoints' model name
  policy::TrainScheduleConfig train;
  sim::task::TaskConfig task;
  nlohmann::json config;               // saved with every checkpoint
  std::vector<std::string> sensors;    // what the environments fill; empty: the task's defaults
  // A fresh network on the CPU. `collects`: the instance that will act in the environments (its
  // make_input may keep per-environment state or randomise inputs for training).
  std::function<std::shared_ptr<policy::RecurrentPolicy>(bool collects)> make_network;
  // train.teacher "layout_explorer": the cue table per goal category (sim::env::CueExplorer).
  std::vector<std::vector<float>> teacher_cues;
};

// Trains `family` from scratch or from run.resume (weights, optimiser and step; the caller has
// already settled which config applies, see checkpoint_config).
TrainResult train_policy(const PolicyFamily& family, const TrainRun& run, const TrainHooks& hooks = {});

}  // namespace segnav::models::rl
