// SegDT's offline phase (SegDT §4.2.1, Eq. 1-2): behaviour cloning on recorded teacher
// trajectories — cross-entropy to the teacher's action distribution, 0.1 x MSE to its value, and
// Mask2Former's segmentation loss on the frames — with the backbone and pixel decoder taken from
// the single-frame segmenter and frozen, the decoder initialised from it. Windows of up to
// context_steps steps, batch 8 trajectories, AdamW with warmup and linear decay, atomic
// checkpoints. Torch-free interface.
#pragma once

#include <functional>
#include <nlohmann/json.hpp>
#include <cstdint>
#include <string>
#include <vector>

#include "models/rl/distributed_config.h"
#include "models/segdt/segdt_config.h"

namespace segnav::models::segdt {

inline constexpr const char* kSegDTModel = "segdt";

struct SegDTTrainOptions {
  SegDTConfig config;
  bool config_given = true;  // false with resume: continue with the checkpoint's config
  std::string out_dir;       // latest.pt (every checkpoint_every steps and at the end); empty: none
  std::string resume;
  std::string device = "cpu";
  long long max_steps = -1;  // stop after this many steps of this run (tests, bench)
  rl::DistributedConfig distributed;  // the online phase: DD-PPO ranks over Gloo
};

struct SegDTProgress {
  std::string phase = "offline";
  long long step = 0, total_steps = 0;  // optimiser steps (offline) or updates (online)
  double loss = 0, action_loss = 0, value_loss = 0, segmentation_loss = 0;  // averages since the last report
  double action_accuracy = 0;  // argmax agreement with the teacher's argmax, same frames
  double goal_iou = 0;         // mean IoU of the mask tokens' predicted goal masks (frames with a goal in view)
  double learning_rate = 0, steps_per_s = 0, elapsed_s = 0, eta_s = 0;
  nlohmann::json validation;   // the last periodic evaluation on val_dataset (null before)
  // Online: environment steps so far, the PPO surrogate, and the rolling success rate and SPL of
  // the last 100 training episodes driven by SegDT (on its own masks) and by the RNN.
  long long env_steps = 0;
  double ppo_loss = 0, rnn_policy_loss = 0;
  double segdt_success = 0, segdt_spl = 0, rnn_success = 0, rnn_spl = 0;
  int segdt_episodes = 0, rnn_episodes = 0;
  nlohmann::json to_json() const;
};

// One training frame as the model saw it, for a live view: the first valid frame of the batch.
struct SegDTPreview {
  long long step = 0;
  int width = 0, height = 0;
  std::string goal;                       // mpcat40 name
  std::vector<std::uint8_t> rgb;          // H x W x 3
  std::vector<std::uint8_t> truth, predicted;  // H x W goal masks (1 = goal)
  double iou = -1;                        // predicted vs truth (-1: both empty)
};

struct SegDTHooks {
  std::function<void(const SegDTProgress&)> on_progress;  // every log_every steps
  std::function<void(const SegDTPreview&)> on_preview;    // every log_every steps
  std::function<bool()> should_stop;                      // checked every step
  std::function<void(const std::string& path, const SegDTProgress&)> on_checkpoint;
};

struct SegDTTrainResult {
  long long step = 0;
  double seconds = 0;
  std::string checkpoint;
  SegDTProgress last;
};

SegDTTrainResult train_segdt_offline(const SegDTTrainOptions& options, const SegDTHooks& hooks = {});

// The checkpoint's parameters, config and metrics without the optimiser state.
void export_segdt(const std::string& checkpoint, const std::string& out);

// Per-step latency at history lengths 1, 16 and 64 with and without the key/value cache, and
// offline training steps/s on synthetic batches of the config's sizes, on `device` (cpu | cuda[:N]).
nlohmann::json bench_segdt(const SegDTConfig& config, int threads, int repeats, int train_steps,
                           const std::string& device = "cpu");

}  // namespace segnav::models::segdt
