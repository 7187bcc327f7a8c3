#include "models/seg/predicted_mask_agent.h"

#include <algorithm>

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

std::vector<std::string> merge_sensors(std::vector<std::string> a, const std::vector<std::string>& b) {
  for (const auto& name : b)
    if (std::find(a.begin(), a.end(), name) == a.end()) a.push_back(name);
  return a;
}

void GoalMaskScore::add(sim::env::SimulatorAccess& sim, const std::vector<std::uint8_t>& category_maps) {
  const auto& obs = sim.observations();
  const std::size_t pixels = static_cast<std::size_t>(obs.height) * obs.width;
  SEGNAV_CHECK(category_maps.size() == pixels * static_cast<std::size_t>(obs.envs),
               "goal-mask scoring: one category map per environment expected");
  const auto truth = obs.get<std::uint8_t>("goal_mask");
  const auto goals = obs.get<std::int32_t>("goal_category");
  last_.assign(static_cast<std::size_t>(obs.envs), -1.0);
  for (int e = 0; e < obs.envs; ++e) {
    if (sim.env(e).idle()) continue;
    const auto offset = static_cast<std::size_t>(e) * pixels;
    const auto predicted = category_mask(category_maps.data() + offset, pixels, goals[static_cast<std::size_t>(e)]);
    const double iou = mask_iou(predicted.data(), truth.data() + offset, pixels);
    last_[static_cast<std::size_t>(e)] = iou;
    const auto& episode = sim.env(e).episode();
    episodes_.add(episode.scene_id, episode.episode_id, predicted.data(), truth.data() + offset, pixels);
    if (iou >= 0) {
      sum_ += iou;
      ++frames_;
    }
  }
}

PredictedMaskAgent::PredictedMaskAgent(std::unique_ptr<sim::env::Agent> inner, std::shared_ptr<Segmenter> segmenter,
                                       bool replace_masks)
    : inner_(std::move(inner)), segmenter_(std::move(segmenter)), replace_masks_(replace_masks) {}

std::vector<std::string> PredictedMaskAgent::sensors() const {
  return merge_sensors(inner_->sensors(), {"rgb", "goal_mask", "goal_category"});
}

std::vector<sim::nav::Action> PredictedMaskAgent::drive(sim::env::SimulatorAccess& sim) {
  const auto& obs = sim.observations();
  prediction_ = segmenter_->predict(obs.get<std::uint8_t>("rgb").data(), obs.envs, obs.height, obs.width);
  score_.add(sim, prediction_);
  if (!replace_masks_) return inner_->drive(sim);
  for (const auto& name : inner_->sensors())
    SEGNAV_CHECK(name == "goal_mask" || !obs.has(name) || !obs.sensor(name).spec().ground_truth,
                 "agent '" + inner_->name() + "' reads the ground-truth sensor '" + name +
                     "': an agent on predicted masks is not handed ground truth");
  std::vector<std::string> shown;  // everything but the ground truth
  for (const auto& name : obs.names())
    if (!obs.sensor(name).spec().ground_truth) shown.push_back(name);
  seen_ = obs.select(shown, name());
  // The goal mask becomes the prediction's: no longer ground truth.
  auto predicted_spec = obs.sensor("goal_mask").spec();
  predicted_spec.ground_truth = false;
  seen_.sensors.insert_or_assign("goal_mask", sim::env::SensorBuffer(predicted_spec, obs.envs));
  const std::size_t pixels = static_cast<std::size_t>(obs.height) * obs.width;
  auto mask = seen_.get<std::uint8_t>("goal_mask");
  const auto goals = obs.get<std::int32_t>("goal_category");
  for (int e = 0; e < obs.envs; ++e) {
    const auto offset = static_cast<std::size_t>(e) * pixels;
    const int goal = goals[static_cast<std::size_t>(e)];
    for (std::size_t i = 0; i < pixels; ++i) mask[offset + i] = goal >= 0 && prediction_[offset + i] == goal;
  }
  auto view = sim.with_observations(seen_);
  return inner_->drive(view);
}

}  // namespace segnav::models::seg
