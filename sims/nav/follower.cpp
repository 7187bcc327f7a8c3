// Greedy geodesic follower: search over turn sequences followed by forward steps.
#include "sims/nav/follower.h"

#include <algorithm>
#include <numbers>

namespace segnav::sim::nav {
namespace {

constexpr float kDegToRad = std::numbers::pi_v<float> / 180.f;
// Stop this far inside the success radius (at most half of it): an agent that stops on the
// border must still count as a success. 1 cm is far above float noise at room scale; a wider
// margin costs a whole forward step whenever the agent is within it of the border.
constexpr float kStopMargin = 0.01f;
// Candidates within this fraction of a step of the best progress count as equally good; the
// one with fewer turns wins (no turning for a fraction of a centimetre).
constexpr float kTieFraction = 0.02f;

}  // namespace

AgentPose apply_action(const PathFinder& path_finder, const AgentPose& pose, Action action,
                       const ActionSpec& spec, bool* collided) {
  if (collided) *collided = false;
  AgentPose next = pose;
  switch (action) {
    case Action::kForward:
      next.position = path_finder.try_step(
          pose.position, pose.position + spec.forward_m * forward_direction(pose.yaw), true,
          collided);
      break;
    case Action::kTurnLeft: next.yaw += spec.turn_deg * kDegToRad; break;
    case Action::kTurnRight: next.yaw -= spec.turn_deg * kDegToRad; break;
    default: break;
  }
  return next;
}

GreedyFollower::GreedyFollower(const PathFinder& path_finder, const ActionSpec& spec,
                               int forward_lookahead)
    : path_finder_(&path_finder), spec_(spec), forward_lookahead_(std::max(1, forward_lookahead)) {}

Action GreedyFollower::next_action(const Eigen::Vector3f& position, float yaw,
                                   const DistanceField& goal, float success_distance) {
  const PathFinder& pf = *path_finder_;
  const float d0 = pf.distance(goal, position);
  const float margin = std::min(kStopMargin, 0.5f * success_distance);
  if (d0 <= success_distance - margin || !std::isfinite(d0)) {
    // Unreachable goals also stop: no action can make progress.
    last_turn_ = Action::kStop;
    return Action::kStop;
  }

  // Candidates: k turns left (k = 0..half), k turns right (k = 1..half-1); half a turn counts
  // once, as left.
  const int half = std::max(1, static_cast<int>(std::lround(180.f / spec_.turn_deg)));
  struct Candidate {
    Action first;
    int turns;
    float progress;  // best geodesic progress per metre walked over the forward steps
  };
  std::vector<Candidate> candidates;
  candidates.reserve(static_cast<std::size_t>(2 * half));
  for (int side = 0; side < 2; ++side) {
    const float sign = side == 0 ? 1.f : -1.f;
    for (int k = side; k <= (side == 0 ? half : half - 1); ++k) {
      AgentPose pose{position, yaw + sign * static_cast<float>(k) * spec_.turn_deg * kDegToRad};
      float best = -kInfinity;
      for (int m = 1; m <= forward_lookahead_; ++m) {
        pose = apply_action(pf, pose, Action::kForward, spec_);
        const float walked = static_cast<float>(m) * spec_.forward_m;
        best = std::max(best, (d0 - pf.distance(goal, pose.position)) / walked);
      }
      const Action first =
          k == 0 ? Action::kForward : (side == 0 ? Action::kTurnLeft : Action::kTurnRight);
      candidates.push_back({first, k, best});
    }
  }

  // Against left/right thrashing: right after a turn, turning back is only allowed when
  // nothing in the direction already taken makes progress.
  const Action opposite = last_turn_ == Action::kTurnLeft    ? Action::kTurnRight
                          : last_turn_ == Action::kTurnRight ? Action::kTurnLeft
                                                             : Action::kStop;
  auto choose = [&](bool allow_opposite) -> const Candidate* {
    float best = -kInfinity;
    for (const auto& c : candidates)
      if (allow_opposite || c.first != opposite) best = std::max(best, c.progress);
    if (!(best > 0.f)) return nullptr;
    const Candidate* pick = nullptr;
    for (const auto& c : candidates) {
      if (!allow_opposite && c.first == opposite) continue;
      if (c.progress < best - kTieFraction) continue;
      // Fewest turns; on equal turns keep turning the way we were.
      if (!pick || c.turns < pick->turns ||
          (c.turns == pick->turns && c.first == last_turn_ && pick->first != last_turn_))
        pick = &c;
    }
    return pick;
  };
  const Candidate* pick = choose(opposite == Action::kStop);
  if (!pick) pick = choose(true);
  Action action;
  if (pick) {
    action = pick->first;
  } else {
    // No sequence makes progress (a cell-sized local minimum of the field): head for the point
    // the field's shortest path goes to next.
    const int c = pf.grid().cell_index(position);
    const int p = pf.grid().is_free(c) ? goal.parent(c) : -1;
    if (p < 0 || p == c) {
      last_turn_ = Action::kStop;
      return Action::kStop;
    }
    const Eigen::Vector2f to = pf.grid().cell_center_xz(p) - Eigen::Vector2f(position.x(), position.z());
    const float want = std::atan2(-to.x(), -to.y());
    float err = std::remainder(want - yaw, 2.f * std::numbers::pi_v<float>);
    if (std::abs(err) <= 0.5f * spec_.turn_deg * kDegToRad)
      action = Action::kForward;
    else
      action = err > 0 ? Action::kTurnLeft : Action::kTurnRight;
  }
  last_turn_ = (action == Action::kTurnLeft || action == Action::kTurnRight) ? action : Action::kStop;
  return action;
}

}  // namespace segnav::sim::nav
