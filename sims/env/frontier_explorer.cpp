#include "sims/env/frontier_explorer.h"

#include <algorithm>
#include <cmath>

#include "sims/core/check.h"
#include "sims/env/environment.h"
#include "sims/render/camera.h"

namespace segnav::sim::env {

namespace {

constexpr float kSeenRange = 4.0f;      // metres of the depth ray marked seen
constexpr float kMinTargetDistance = 0.75f;  // nearer frontiers are what the next look will clear
constexpr int kMaxStepsOnTarget = 60;   // a target not reached by then is dropped
constexpr float kTargetReached = 0.3f;  // metres
constexpr float kCuePull = 4.0f;        // metres of path a unit of cue weight is worth
constexpr float kCueReach = 2.5f;       // a cue pulls the frontiers this close to it

}  // namespace

void FrontierExplorer::start_episode(const Environment& env) {
  const auto& grid = env.assets().path_finder->grid();
  seen_.assign(static_cast<std::size_t>(grid.cell_count()), 0);
  cue_weight_.assign(static_cast<std::size_t>(grid.cell_count()), 0.f);
  cues_seen_.clear();
  goal_seen_ = false;
  target_ = -1;
  steps_on_target_ = 0;
  target_field_.reset();
  follower_ = std::make_unique<nav::GreedyFollower>(*env.assets().path_finder, env.config().actions);
}

// Marks the cells along the middle row's depth rays (at pitch 0 that row looks level), and where
// the frame shows a cue category, the cell under it.
void FrontierExplorer::look(const Environment& env, std::span<const float> cues) {
  const render::Frame& frame = env.frame();
  const render::CameraPose pose = env.camera_pose();
  if (frame.depth.empty() || std::abs(pose.pitch) > 1e-3f) return;
  const auto& grid = env.assets().path_finder->grid();
  const render::CameraSpec& spec = env.config().camera;
  const render::CameraBasis basis(pose);
  if (!cues.empty() && !frame.category.empty())
    for (int y = 0; y < frame.height; y += 2)
      for (int x = 0; x < frame.width; x += 2) {
        const std::size_t i = static_cast<std::size_t>(y) * frame.width + x;
        const std::size_t c = frame.category[i];
        if (c >= cues.size() || cues[c] <= 0 || frame.depth[i] <= 0) continue;
        const Eigen::Vector3f p = basis.origin + frame.depth[i] * render::pixel_ray(spec, basis, x, y);
        const int cell = grid.cell_index(p);
        if (cell < 0 || cue_weight_[static_cast<std::size_t>(cell)] >= cues[c]) continue;
        cue_weight_[static_cast<std::size_t>(cell)] = cues[c];
        cues_seen_.push_back({{p.x(), p.z()}, cues[c]});
      }
  const int row = frame.height / 2;
  const float step = grid.cell_size() * 0.5f;
  for (int x = 0; x < frame.width; x += 2) {
    float d = frame.depth[static_cast<std::size_t>(row) * frame.width + x];
    d = d > 0 ? std::min(d, kSeenRange) : kSeenRange;
    const Eigen::Vector3f dir = render::pixel_ray(spec, basis, x, row);
    const float length = d * std::hypot(dir.x(), dir.z());
    for (float s = 0; s <= length; s += step) {
      const Eigen::Vector3f p = basis.origin + dir * (d * s / length);
      const int cell = grid.cell_index(p);
      if (cell >= 0) seen_[static_cast<std::size_t>(cell)] = 1;
    }
  }
}

bool FrontierExplorer::pick_target(const Environment& env) {
  const auto& grid = env.assets().path_finder->grid();
  const nav::DistanceField from_agent = nav::point_goal_field(grid, env.pose().position);
  auto unseen_free = [&](int i, int j) { return grid.is_free(i, j) && !seen_[static_cast<std::size_t>(grid.index(i, j))]; };
  int best = -1;
  float best_distance = nav::kInfinity;
  for (int j = 0; j < grid.height(); ++j)
    for (int i = 0; i < grid.width(); ++i) {
      const int c = grid.index(i, j);
      if (!grid.is_free(c) || !seen_[static_cast<std::size_t>(c)]) continue;
      if (!unseen_free(i - 1, j) && !unseen_free(i + 1, j) && !unseen_free(i, j - 1) && !unseen_free(i, j + 1)) continue;
      float d = from_agent.at(c);
      if (d < kMinTargetDistance || !std::isfinite(d)) continue;
      const Eigen::Vector2f xz = grid.cell_center_xz(c);
      float pull = 0.f;
      for (const Cue& cue : cues_seen_)
        pull = std::max(pull, cue.weight * std::max(0.f, 1.f - (cue.xz - xz).norm() / kCueReach));
      d -= kCuePull * pull;
      if (d < best_distance) best_distance = d, best = c;
    }
  target_ = best;
  steps_on_target_ = 0;
  if (best < 0) return false;
  const Eigen::Vector2f xz = grid.cell_center_xz(best);
  target_field_ = std::make_shared<const nav::DistanceField>(
      nav::point_goal_field(grid, Eigen::Vector3f(xz.x(), env.pose().position.y(), xz.y())));
  return true;
}

nav::Action FrontierExplorer::next_action(Environment& env, std::span<const float> cues) {
  if (env.steps() == 0 || env.steps() < last_steps_ || !follower_) start_episode(env);
  last_steps_ = env.steps();
  goal_seen_ = goal_seen_ || env.goal_fraction() >= env.config().min_goal_pixels;
  if (goal_seen_) return env.viewing_oracle_action();
  look(env, cues);
  if ((target_ < 0 || ++steps_on_target_ > kMaxStepsOnTarget) && !pick_target(env))
    return nav::Action::kTurnLeft;  // nothing left to explore from here: look around
  const nav::Action action = follower_->next_action(env.pose().position, env.pose().yaw, *target_field_, kTargetReached);
  if (action != nav::Action::kStop) return action;
  target_ = -1;  // reached: look around once, then pick the next frontier
  return nav::Action::kTurnLeft;
}

std::vector<nav::Action> FrontierExplorerAgent::drive(SimulatorAccess& sim) {
  explorers_.resize(static_cast<std::size_t>(sim.size()));
  std::vector<nav::Action> actions(static_cast<std::size_t>(sim.size()), nav::Action::kStop);
  for (int i = 0; i < sim.size(); ++i) {
    auto& env = sim.env(i);
    if (env.idle()) continue;
    const auto cues = cues_.empty() ? std::span<const float>() : goal_cues(cues_, env.goal_category(), name());
    actions[static_cast<std::size_t>(i)] = explorers_[static_cast<std::size_t>(i)].next_action(env, cues);
  }
  return actions;
}

}  // namespace segnav::sim::env
