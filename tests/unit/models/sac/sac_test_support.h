// Shared by the SAC tests: a config small enough to train a few updates in seconds.
#pragma once

#include "models/sac/sac_config.h"

namespace segnav::models::sac::test {

// A config small enough to train a few updates in seconds.
inline SacConfig tiny_config() {
  SacConfig c;
  c.model.base_channels = 4;
  c.model.groups = 2;
  c.model.temporal_channels = 8;
  c.model.sensor_hidden = 16;
  c.model.fusion_dim = 16;
  c.model.head_hidden = 16;
  c.task.camera.width = c.task.camera.height = 16;
  c.sac.batch_size = 8;
  c.sac.learning_starts = 64;
  c.sac.replay_capacity = 4000;
  c.train.envs_per_worker = 2;
  c.train.chunk_steps = 4;
  c.train.scenes = "train:4";
  c.train.evaluators = 0;
  c.train.workers = 2;
  c.train.updates = 60;
  c.train.push_every = 5;
  c.train.log_every = 5;
  c.train.checkpoint_every = 1000;
  c.train.timeout_s = 30;
  c.validate();
  return c;
}

}  // namespace segnav::models::sac::test
