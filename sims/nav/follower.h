// The shortest-path expert for the discrete action space (after Habitat's
// GreedyGeodesicFollower): it looks one turn sequence plus a few forward steps ahead on the real
// motion model (try_step with sliding) and takes the first action of the sequence that makes the
// most geodesic progress per metre walked. It is the teacher for imitation and the
// "shortest-path follower" baseline.
#pragma once

#include <Eigen/Core>
#include <cmath>

#include "sims/nav/actions.h"
#include "sims/nav/geodesic.h"
#include "sims/nav/path_finder.h"

namespace segnav::sim::nav {

// Position on the floor and heading: yaw in radians about +Y, 0 looks along -Z, positive turns
// left (counter-clockwise seen from above).
struct AgentPose {
  Eigen::Vector3f position{0, 0, 0};
  float yaw = 0.f;
};

inline Eigen::Vector3f forward_direction(float yaw) {
  return {-std::sin(yaw), 0.f, -std::cos(yaw)};
}

// The motion model of the tasks: forward uses try_step with sliding; turns change yaw only; look
// up/down and stop leave the pose as it is. *collided says whether a forward step was blocked.
AgentPose apply_action(const PathFinder& path_finder, const AgentPose& pose, Action action,
                       const ActionSpec& spec, bool* collided = nullptr);

class GreedyFollower {
 public:
  // `forward_lookahead`: forward steps simulated after each turn sequence.
  explicit GreedyFollower(const PathFinder& path_finder, const ActionSpec& spec = {},
                          int forward_lookahead = 2);

  // kStop when the distance in `goal` is within success_distance (less a small margin, so that
  // stopping is a success despite float noise); otherwise kForward, kTurnLeft or kTurnRight.
  Action next_action(const Eigen::Vector3f& position, float yaw, const DistanceField& goal,
                     float success_distance);
  // Forget the previous turn (call at the start of an episode).
  void reset() { last_turn_ = Action::kStop; }

  const ActionSpec& spec() const { return spec_; }

 private:
  const PathFinder* path_finder_;
  ActionSpec spec_;
  int forward_lookahead_;
  Action last_turn_ = Action::kStop;  // the previous action when it was a turn
};

}  // namespace segnav::sim::nav
