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

class PredictedMaskAgent : public sim::env::Agent {
 public:
  PredictedMaskAgent(std::unique_ptr<sim::env::Agent> inner, std::shared_ptr<Segmenter> segmenter,
                     bool replace_masks = true);
  std::string name() const override { return inner_->name() + (replace_masks_ ? "+predicted_masks" : ""); }
  // Throws segnav::Error when the observations carry no RGB (the task must render it).
  std::vector<sim::nav::Action> act(sim::env::VectorEnv& envs, const sim::env::ObservationBatch& obs) override;

  // IoU of the predicted and true goal masks, averaged over the steps where either is non-empty.
  double mean_goal_iou() const { return iou_frames_ > 0 ? iou_sum_ / iou_frames_ : 0.0; }
  long long iou_frames() const { return iou_frames_; }
  // The last step's category maps (envs x H x W) and per-environment goal-mask IoU (-1: both empty).
  const std::vector<std::uint8_t>& last_prediction() const { return prediction_; }
  const std::vector<double>& last_goal_iou() const { return last_iou_; }
  const EpisodeIou& episode_iou() const { return episode_iou_; }

 private:
  std::unique_ptr<sim::env::Agent> inner_;
  std::shared_ptr<Segmenter> segmenter_;
  bool replace_masks_;
  EpisodeIou episode_iou_;
  sim::env::ObservationBatch seen_;
  std::vector<std::uint8_t> prediction_;
  std::vector<double> last_iou_;
  double iou_sum_ = 0;
  long long iou_frames_ = 0;
};

// 1 where the category map shows `category` (none for a negative category).
std::vector<std::uint8_t> category_mask(const std::uint8_t* map, std::size_t n, int category);

// IoU of two binary masks of n pixels; -1 when both are empty.
double mask_iou(const std::uint8_t* a, const std::uint8_t* b, std::size_t n);

}  // namespace segnav::models::seg
