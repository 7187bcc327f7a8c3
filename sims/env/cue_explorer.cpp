#include "sims/env/cue_explorer.h"

#include <algorithm>
#include <cmath>
#include <string>

#include "sims/core/check.h"

namespace segnav::sim::env {
namespace {

// A cue counts once it covers this share of the frame (16 pixels at 64 x 64, as a detection).
constexpr double kCueMinShare = 16.0 / 4096.0;
// A cue has been walked up to once its mean depth is below this (metres).
constexpr float kCueReachedM = 1.5f;
// A cue is given up after this many steps of pursuit (one that cannot be walked up to).
constexpr int kCuePursuitSteps = 40;
// The cue is ahead while its centroid lies within this share of the image width of the centre.
constexpr double kCueAheadShare = 0.125;
// The way ahead is clear while the nearest surface in the middle quarter is further than this.
constexpr float kCueClearanceM = 1.0f;

struct CueInView {
  int category = -1;
  double centre_x = 0;  // centroid column / width - 0.5 (negative: left)
  float mean_depth = 0;
};

}  // namespace

void CueExplorer::start_episode(std::size_t categories) {
  goal_seen_ = false;
  tried_.assign(categories, 0);
  pursued_ = -1;
  pursuit_steps_ = 0;
}

nav::Action CueExplorer::next_action(Environment& env, std::span<const float> cues, float stop_distance) {
  if (env.steps() == 0 || env.steps() < last_steps_ || tried_.size() != cues.size()) start_episode(cues.size());
  last_steps_ = env.steps();
  goal_seen_ = goal_seen_ || env.goal_fraction() >= env.config().min_goal_pixels;
  const auto& frame = env.frame();
  if (goal_seen_ || frame.depth.empty() || frame.category.empty()) return env.exploring_oracle_action(stop_distance);

  // The untried cues in view: pixels, column sum and depth sum per category.
  const int W = frame.width, H = frame.height;
  const float far = env.config().camera.far_m;
  std::vector<double> pixels(cues.size(), 0), columns(cues.size(), 0), depths(cues.size(), 0);
  float nearest_ahead = far;
  for (int y = 0; y < H; ++y)
    for (int x = 0; x < W; ++x) {
      const auto p = static_cast<std::size_t>(y * W + x);
      const float d = frame.depth[p] > 0 ? frame.depth[p] : far;
      if (x >= 3 * W / 8 && x < 5 * W / 8 && y >= H / 4 && y < 4 * H / 5) nearest_ahead = std::min(nearest_ahead, d);
      const std::size_t c = frame.category[p];
      if (c >= cues.size() || !(cues[c] > 0) || tried_[c]) continue;
      pixels[c] += 1;
      columns[c] += x;
      depths[c] += d;
    }
  const double frame_pixels = static_cast<double>(W) * H;
  for (;;) {
    CueInView best;
    for (std::size_t c = 0; c < cues.size(); ++c) {
      if (tried_[c] || pixels[c] < kCueMinShare * frame_pixels) continue;
      const float depth = static_cast<float>(depths[c] / pixels[c]);
      // The strongest cue first; of equal ones, the nearest.
      if (best.category >= 0 && (cues[c] < cues[static_cast<std::size_t>(best.category)] ||
                                 (cues[c] == cues[static_cast<std::size_t>(best.category)] && depth >= best.mean_depth)))
        continue;
      best = {static_cast<int>(c), columns[c] / pixels[c] / W - 0.5, depth};
    }
    if (best.category < 0) return env.exploring_oracle_action(stop_distance);
    if (best.category != pursued_) {
      pursued_ = best.category;
      pursuit_steps_ = 0;
    }
    const bool centred = std::abs(best.centre_x) <= kCueAheadShare;
    // Walked up to, given up, or straight ahead behind an obstacle: the next cue, or exploring.
    if (best.mean_depth < kCueReachedM || ++pursuit_steps_ > kCuePursuitSteps ||
        (centred && nearest_ahead <= kCueClearanceM)) {
      tried_[static_cast<std::size_t>(best.category)] = 1;
      pursued_ = -1;
      continue;
    }
    if (!centred) return best.centre_x < 0 ? nav::Action::kTurnLeft : nav::Action::kTurnRight;
    return nav::Action::kForward;
  }
}

std::span<const float> goal_cues(const CueTable& cues, int goal, const std::string& agent) {
  SEGNAV_CHECK(goal >= 0 && goal < static_cast<int>(cues.size()),
               agent + ": the goal category " + std::to_string(goal) + " has no row in the cue table");
  return cues[static_cast<std::size_t>(goal)];
}

CueExplorerAgent::CueExplorerAgent(CueTable cues, float stop_distance)
    : cues_(std::move(cues)), stop_distance_(stop_distance) {}

std::vector<nav::Action> CueExplorerAgent::drive(SimulatorAccess& sim) {
  explorers_.resize(static_cast<std::size_t>(sim.size()));
  std::vector<nav::Action> actions(static_cast<std::size_t>(sim.size()), nav::Action::kStop);
  for (int i = 0; i < sim.size(); ++i) {
    auto& env = sim.env(i);
    if (env.idle()) continue;
    actions[static_cast<std::size_t>(i)] =
        explorers_[static_cast<std::size_t>(i)].next_action(env, goal_cues(cues_, env.goal_category(), name()), stop_distance_);
  }
  return actions;
}

}  // namespace segnav::sim::env
