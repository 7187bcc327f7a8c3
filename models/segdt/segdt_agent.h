// SegDT as an evaluator agent: one key/value cache per environment (cleared at each episode
// start), the frozen image features batched over the environments, then one incremental step per
// environment. Goal masks are SegDT's own prediction (`predicted`) or the ground truth
// (`ground_truth`, the "SegDT+GT" row). The IoU of each predicted goal mask with the ground truth
// is kept for reporting and streaming, per step and per episode. Torch-free interface.
#pragma once

#include <memory>
#include <nlohmann/json.hpp>
#include <string>

#include "models/seg/predicted_mask_agent.h"
#include "sims/env/agents.h"

namespace segnav::models::segdt {

class SegDTNetImpl;

// The network inside is a learned agent (it sees RGB, depth, the goal category and the previous
// action; the goal mask only with ground-truth masks); this wrapper scores its predicted masks
// against the ground truth on the simulator's side.
class SegDTAgent : public sim::env::Agent {
 public:
  // Throws segnav::Error for a file that is not a SegDT checkpoint, an unknown goal_masks or a
  // stop_confidence outside [0, 1] (see policy::pick_actions).
  SegDTAgent(const std::string& checkpoint, const std::string& device, const std::string& goal_masks,
             bool sample = false, std::uint64_t seed = 1, float stop_confidence = 0.f);
  // Acts with a network in training (the online phase): the caller keeps it in eval mode while
  // the agent acts.
  SegDTAgent(std::shared_ptr<SegDTNetImpl> net, const std::string& device, const std::string& goal_masks, bool sample,
             std::uint64_t seed, float stop_confidence = 0.f);
  ~SegDTAgent() override;
  std::string name() const override;
  std::vector<std::string> sensors() const override;
  // Frames of another size are resized to the model's resolution, and its predicted maps back to
  // the frame size.
  std::vector<sim::nav::Action> drive(sim::env::SimulatorAccess& sim) override;

  const std::string& goal_masks() const;
  // IoU of the predicted and true goal masks, averaged over the steps where either is non-empty.
  double mean_goal_iou() const;
  long long iou_frames() const;
  // The last step's predicted category maps (envs x H x W; empty with ground-truth masks) and
  // per-environment goal-mask IoU (-1: both empty or not predicted).
  const std::vector<std::uint8_t>& last_prediction() const;
  const std::vector<double>& last_goal_iou() const;
  // The last step's action distributions (envs x actions; zero for idle environments).
  const std::vector<float>& last_probs() const;
  const nlohmann::json& training_metrics() const;
  // Per-episode IoU of the predicted goal masks (pixels of the episode's frames pooled).
  const seg::EpisodeIou& episode_iou() const;
  // What the agent saw when it stopped, for episodes that ended by its stop (null otherwise):
  // "step" (actions taken, the stop included), "stop_probability", and with its own masks the
  // goal mask's "iou" with the truth (-1: both empty) and, for "predicted" and "ground_truth",
  // the mask's "area" (fraction of the frame) and "mean_depth" / "min_depth" (metres; null when
  // empty), the statistics its mask token reads. Read on the simulator's side.
  nlohmann::json stop_record(const std::string& scene_id, const std::string& episode_id) const;

 private:
  struct State;
  std::unique_ptr<State> state_;
};

}  // namespace segnav::models::segdt
