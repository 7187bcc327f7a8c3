// SegDT's online phase (SegDT §4.2.2, Fig. 3): the GoalReacher RNN collects rollouts on
// ground-truth goal masks over the training scenes and keeps learning by PPO; SegDT learns from the
// same rollouts by cross-entropy distillation to the RNN's action distribution, Eq. 2's
// segmentation loss on the frames and a value regression to the GAE returns. With
// online.segdt_acts > 0 SegDT drives a share of the environments on its own masks while the RNN
// labels every step, and learns by PPO on those steps too. Checkpoints: latest.pt (SegDT) and rnn.pt (the RNN) in out_dir.
// Torch-free interface.
#pragma once

#include "models/segdt/segdt_trainer.h"

namespace segnav::models::segdt {

// options.config.online sets the run; options.resume continues one (SegDT, RNN, both optimisers
// and the update count); options.max_steps bounds the updates of this run.
SegDTTrainResult train_segdt_online(const SegDTTrainOptions& options, const SegDTHooks& hooks = {});

}  // namespace segnav::models::segdt
