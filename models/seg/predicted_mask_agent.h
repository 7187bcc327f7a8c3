// An agent that sees the segmenter's goal mask instead of the ground truth (SegDT Table 1, "RNN
// with predicted segmentation"): each step the segmenter labels every environment's RGB frame and
// the goal mask becomes its pixels of the goal category; the wrapped agent acts on that. The IoU
// of each predicted goal mask with the ground truth is kept for reporting, per step and per
// episode. With replace_masks false it only observes: the wrapped agent still sees the ground
// truth (the baseline next to a SegDT agent that segments for itself).
#pragma once

#include <map>
#include <memory>
#include <string>

#include "models/seg/segmenter_trainer.h"
#include "sims/env/agents.h"

namespace segnav::models::seg {

// Goal-mask IoU per episode (scene id + episode id) with the pixels of all its frames pooled:
// the per-episode IoU of the goal category that SegDT's Table 2 averages over episodes.
class EpisodeIou {
 public:
  // Adds one frame's n-pixel predicted and true masks.
  void add(const std::string& scene_id, const std::string& episode_id, const std::uint8_t* predicted,
           const std::uint8_t* truth, std::size_t n);
  // Intersection over union of the episode's frames, or -1 when both were empty throughout.
  double iou(const std::string& scene_id, const std::string& episode_id) const;

 private:
  std::map<std::string, std::pair<long long, long long>> counts_;  // intersection, union
};

// Predicted goal masks scored against the ground truth. It reads the simulator (episode ids, the
// true goal mask), so it lives on the privileged side, in the wrappers around learned agents.
class GoalMaskScore {
 public:
  // Scores category maps (envs x H x W; the goal category's pixels are the predicted mask) against
  // the true goal masks of sim.observations(), for the active environments.
  void add(sim::env::SimulatorAccess& sim, const std::vector<std::uint8_t>& category_maps);
  // IoU of the predicted and true goal masks, averaged over the steps where either is non-empty.
  double mean_goal_iou() const { return frames_ > 0 ? sum_ / frames_ : 0.0; }
  long long iou_frames() const { return frames_; }
  const std::vector<double>& last_goal_iou() const { return last_; }  // per environment, -1: both empty
  const EpisodeIou& episode_iou() const { return episodes_; }

 private:
  EpisodeIou episodes_;
  std::vector<double> last_;
  double sum_ = 0;
  long long frames_ = 0;
};

class PredictedMaskAgent : public sim::env::Agent {
 public:
  PredictedMaskAgent(std::unique_ptr<sim::env::Agent> inner, std::shared_ptr<Segmenter> segmenter,
                     bool replace_masks = true);
  std::string name() const override { return inner_->name() + (replace_masks_ ? "+predicted_masks" : ""); }
  // The wrapped agent's sensors, RGB for the segmenter, the goal mask and category for scoring.
  std::vector<std::string> sensors() const override;
  // With replace_masks, the wrapped agent's observations hold the predicted goal mask and no
  // ground-truth semantics; a wrapped agent that names a ground-truth sensor is refused
  // (segnav::Error) rather than handed the truth.
  std::vector<sim::nav::Action> drive(sim::env::SimulatorAccess& sim) override;

  double mean_goal_iou() const { return score_.mean_goal_iou(); }
  long long iou_frames() const { return score_.iou_frames(); }
  // The last step's category maps (envs x H x W) and per-environment goal-mask IoU (-1: both empty).
  const std::vector<std::uint8_t>& last_prediction() const { return prediction_; }
  const std::vector<double>& last_goal_iou() const { return score_.last_goal_iou(); }
  const EpisodeIou& episode_iou() const { return score_.episode_iou(); }

 private:
  std::unique_ptr<sim::env::Agent> inner_;
  std::shared_ptr<Segmenter> segmenter_;
  bool replace_masks_;
  GoalMaskScore score_;
  sim::env::ObservationBatch seen_;
  std::vector<std::uint8_t> prediction_;
};

// 1 where the category map shows `category` (none for a negative category).
std::vector<std::uint8_t> category_mask(const std::uint8_t* map, std::size_t n, int category);

// IoU of two binary masks of n pixels; -1 when both are empty.
double mask_iou(const std::uint8_t* a, const std::uint8_t* b, std::size_t n);

// `a` then the names of `b` not in it.
std::vector<std::string> merge_sensors(std::vector<std::string> a, const std::vector<std::string>& b);

}  // namespace segnav::models::seg
