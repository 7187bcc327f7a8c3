#include "models/lstde/lstde_training.h"

#include <fstream>

#include "models/lstde/lstde_net.h"
#include "models/rl/policy_training.h"
#include "sims/core/check.h"
#include "sims/env/co_detection.h"
#include "sims/env/cue_explorer.h"
#include "sims/env/frontier_explorer.h"

namespace segnav::models::lstde {

nlohmann::json layout_prior_counts(const LstdeConfig& config, int threads) {
  if (config.prior_counts.is_object()) return config.prior_counts;
  if (!config.prior.empty()) {
    std::ifstream in(config.prior);
    SEGNAV_CHECK(in.good(), config.prior + ": cannot read the layout prior");
    try {
      auto json = nlohmann::json::parse(in);
      LayoutPrior::from_json(json, config.prior_smoothing);  // names what is missing
      return json;
    } catch (const nlohmann::json::parse_error& e) {
      throw Error(config.prior + ": not valid JSON (" + e.what() + ")");
    } catch (const Error& e) {
      throw Error(config.prior + ": " + e.what());
    }
  }
  sim::env::CoDetectionRequest request;
  request.scenes = config.prior_scenes;
  request.frames_per_scene = config.prior_frames;
  request.seed = config.train.seed;
  request.threads = threads;
  return sim::env::co_detections(config.task, request).to_json();
}

std::vector<std::vector<float>> layout_cues(LstdeConfig config, int threads) {
  config.prior_counts = layout_prior_counts(config, threads);
  return config.teacher_cues();
}

std::unique_ptr<sim::env::Agent> make_teacher_agent(LstdeConfig config, int threads) {
  const auto& t = config.train;
  if (t.teacher == "layout_explorer") return std::make_unique<sim::env::CueExplorerAgent>(layout_cues(config, threads), t.teacher_stop_distance);
  if (t.teacher == "frontier_explorer") return std::make_unique<sim::env::FrontierExplorerAgent>();
  if (t.teacher == "explorer") return std::make_unique<sim::env::ShortestPathAgent>(true, t.teacher_stop_distance);
  return std::make_unique<sim::env::ShortestPathAgent>();
}

rl::TrainResult train_lstde(const LstdeTrainOptions& options, const rl::TrainHooks& hooks) {
  auto json = rl::checkpoint_config(options.resume, "lstde", options.config.to_json(), options.config_given);
  auto config = LstdeConfig::from_json(json);
  if (options.setting) config.setting = *options.setting;
  config.prior_counts = layout_prior_counts(config, config.train.threads);
  const auto prior = config.layout_prior();
  const float mask = config.training_mask_probability();
  const std::uint64_t mask_seed = config.train.seed * 31337 + static_cast<std::uint64_t>(options.distributed.rank);
  rl::PolicyFamily family;
  family.model = "lstde";
  family.train = config.train;
  family.task = config.task;
  family.config = config.to_json();
  if (config.train.teacher == "layout_explorer") family.teacher_cues = config.teacher_cues();
  family.sensors = LstdeObservationEncoder::sensors();
  if (config.task.rgb) family.sensors.push_back("rgb");  // for whoever watches (the job's live view)
  const float layout_mask = config.layout_mask_probability;
  family.make_network = [model = config.model, prior, mask, layout_mask, mask_seed](bool collects) {
    auto net = std::make_shared<LstdeNetImpl>(model, prior);
    if (collects && mask > 0) net->encoder().set_episode_masking(mask, mask_seed);
    if (collects && layout_mask > 0) net->encoder().set_layout_masking(layout_mask, mask_seed * 7 + 1);
    return net;
  };
  return rl::train_policy(family, options, hooks);
}

}  // namespace segnav::models::lstde
