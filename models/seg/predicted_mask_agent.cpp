#include "models/seg/predicted_mask_agent.h"

#include "sims/core/check.h"

namespace segnav::models::seg {

std::vector<std::uint8_t> category_mask(const std::uint8_t* map, std::size_t n, int category) {
  std::vector<std::uint8_t> mask(n);
  for (std::size_t i = 0; i < n; ++i) mask[i] = category >= 0 && map[i] == category;
  return mask;
}

double mask_iou(const std::uint8_t* a, const std::uint8_t* b, std::size_t n) {
  std::size_t both = 0, either = 0;
  for (std::size_t i = 0; i < n; ++i) {
    both += a[i] && b[i];
    either += a[i] || b[i];
  }
  return either == 0 ? -1.0 : static_cast<double>(both) / static_cast<double>(either);
}

void EpisodeIou::add(const std::string& scene_id, const std::string& episode_id, const std::uint8_t* predicted,
                     const std::uint8_t* truth, std::size_t n) {
  auto& [both, either] = counts_[scene_id + "\n" + episode_id];
  for (std::size_t i = 0; i < n; ++i) {
    both += predicted[i] && truth[i];
    either += predicted[i] || truth[i];
  }
}

double EpisodeIou::iou(const std::string& scene_id, const std::string& episode_id) const {
  const auto it = counts_.find(scene_id + "\n" + episode_id);
  return it == counts_.end() || it->second.second == 0
             ? -1.0
             : static_cast<double>(it->second.first) / static_cast<double>(it->second.second);
}

PredictedMaskAgent::PredictedMaskAgent(std::unique_ptr<sim::env::Agent> inner, std::shared_ptr<Segmenter> segmenter,
                                       bool replace_masks)
    : inner_(std::move(inner)), segmenter_(std::move(segmenter)), replace_masks_(replace_masks) {}

std::vector<sim::nav::Action> PredictedMaskAgent::act(sim::env::VectorEnv& envs, const sim::env::ObservationBatch& obs) {
  const std::size_t pixels = static_cast<std::size_t>(obs.height) * obs.width;
  SEGNAV_CHECK(obs.rgb.size() == pixels * 3 * static_cast<std::size_t>(obs.envs),
               "predicted goal masks need RGB observations: the task must render rgb");
  prediction_ = segmenter_->predict(obs.rgb.data(), obs.envs, obs.height, obs.width);
  seen_ = obs;
  last_iou_.assign(static_cast<std::size_t>(obs.envs), -1.0);
  for (int e = 0; e < obs.envs; ++e) {
    const auto offset = static_cast<std::size_t>(e) * pixels;
    const int goal = obs.goal_category[static_cast<std::size_t>(e)];
    for (std::size_t i = 0; i < pixels; ++i) seen_.goal_mask[offset + i] = goal >= 0 && prediction_[offset + i] == goal;
    if (envs.env(e).idle()) continue;
    const double iou = mask_iou(seen_.goal_mask.data() + offset, obs.goal_mask.data() + offset, pixels);
    last_iou_[static_cast<std::size_t>(e)] = iou;
    episode_iou_.add(envs.env(e).episode().scene_id, envs.env(e).episode().episode_id, seen_.goal_mask.data() + offset,
                     obs.goal_mask.data() + offset, pixels);
    if (iou >= 0) {
      iou_sum_ += iou;
      ++iou_frames_;
    }
  }
  return inner_->act(envs, replace_masks_ ? seen_ : obs);
}

}  // namespace segnav::models::seg
