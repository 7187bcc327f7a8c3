// Training L-sTDE's navigation model through the shared loop (models/rl/policy_training.h):
// DAgger from the shortest-path follower, then PPO, with S and G masked in a share of the
// episodes as the setting asks (I: none, II: all, for pi-bar; III: mask_probability). The layout
// prior alpha* is read or counted first and travels in every checkpoint. Torch-free interface.
#pragma once

#include <optional>
#include <string>

#include "models/lstde/lstde_config.h"
#include "models/rl/trainer.h"
#include "sims/env/agents.h"

namespace segnav::models::lstde {

struct LstdeTrainOptions : rl::TrainRun {
  LstdeConfig config;
  bool config_given = true;        // false with resume: continue with the checkpoint's config
  std::optional<Setting> setting;  // overrides the config's
};

rl::TrainResult train_lstde(const LstdeTrainOptions& options, const rl::TrainHooks& hooks = {});

// The co-detection counts `config` trains with: its prior_counts, else the JSON file `prior`,
// else counted over prior_scenes (prior_frames views each). Throws segnav::Error naming the file.
nlohmann::json layout_prior_counts(const LstdeConfig& config, int threads);

// The layout-guided oracles' cue table per goal category (LstdeConfig::teacher_cues) with the
// prior read or counted first, as layout_prior_counts does.
std::vector<std::vector<float>> layout_cues(LstdeConfig config, int threads);

// The teacher `config` names as an agent: the layout-guided exploring oracle with the config's
// cue table ("layout_explorer"; its prior counted first if the config has none), the exploring
// oracle ("explorer") or the shortest-path follower, with train.teacher_stop_distance.
std::unique_ptr<sim::env::Agent> make_teacher_agent(LstdeConfig config, int threads);

}  // namespace segnav::models::lstde
