// A frontier-based exploring oracle: it remembers which floor cells it has seen (along the depth
// image's middle row, out to kSeenRange) and walks to the nearest frontier, a seen free cell next
// to an unseen free one, until the goal has been in view; then it acts as spf-view does. The
// depth-band explorer (Environment::exploring_oracle_action) was made for one-to-six-room
// apartments and spends most of a house episode colliding; this one plans on the navigation grid
// (privileged, as every oracle is) but only towards what it has seen.
#pragma once

#include <memory>
#include <vector>

#include "sims/env/agents.h"
#include "sims/nav/follower.h"
#include "sims/nav/geodesic.h"

namespace segnav::sim::env {

class FrontierExplorer {
 public:
  nav::Action next_action(Environment& env);

 private:
  void start_episode(const Environment& env);
  void look(const Environment& env);
  bool pick_target(const Environment& env);

  int last_steps_ = -1;
  bool goal_seen_ = false;
  std::vector<char> seen_;
  int target_ = -1, steps_on_target_ = 0;
  std::shared_ptr<const nav::DistanceField> target_field_;
  std::unique_ptr<nav::GreedyFollower> follower_;
};

// "frontier-explorer" as an agent (evaluation).
class FrontierExplorerAgent : public Agent {
 public:
  std::string name() const override { return "frontier-explorer"; }
  std::vector<nav::Action> drive(SimulatorAccess& sim) override;

 private:
  std::vector<FrontierExplorer> explorers_;
};

}  // namespace segnav::sim::env
