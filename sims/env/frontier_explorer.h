// A frontier-based exploring oracle: it remembers which floor cells it has seen (along the depth
// image's middle row, out to kSeenRange) and walks to the nearest frontier, a seen free cell next
// to an unseen free one, until the goal has been in view; then it acts as spf-view does. The
// depth-band explorer (Environment::exploring_oracle_action) was made for one-to-six-room
// apartments and spends most of a house episode colliding; this one plans on the navigation grid
// (privileged, as every oracle is) but only towards what it has seen.
//
// With a cue table (the layout prior's, as CueExplorer takes it) it is layout-guided: the objects
// it has seen that the prior ties to the goal pull it to the frontiers near them, by up to
// kCuePull metres of path per unit of cue weight.
#pragma once

#include <span>

#include <memory>
#include <vector>

#include "sims/env/agents.h"
#include "sims/env/cue_explorer.h"
#include "sims/nav/follower.h"
#include "sims/nav/geodesic.h"

namespace segnav::sim::env {

class FrontierExplorer {
 public:
  // `cues[c]` > 0: category c is a cue for the episode's goal; empty: layout-free.
  nav::Action next_action(Environment& env, std::span<const float> cues = {});

 private:
  struct Cue {
    Eigen::Vector2f xz;
    float weight;
  };
  void start_episode(const Environment& env);
  void look(const Environment& env, std::span<const float> cues);
  bool pick_target(const Environment& env);

  int last_steps_ = -1;
  bool goal_seen_ = false;
  std::vector<char> seen_;
  std::vector<float> cue_weight_;  // per grid cell, the strongest cue seen there
  std::vector<Cue> cues_seen_;
  int target_ = -1, steps_on_target_ = 0;
  std::shared_ptr<const nav::DistanceField> target_field_;
  std::unique_ptr<nav::GreedyFollower> follower_;
};

// "frontier-explorer" as an agent (evaluation); with a cue table per goal category
// (CueTable), "layout-frontier-explorer".
class FrontierExplorerAgent : public Agent {
 public:
  explicit FrontierExplorerAgent(CueTable cues = {}) : cues_(std::move(cues)) {}
  std::string name() const override { return cues_.empty() ? "frontier-explorer" : "layout-frontier-explorer"; }
  std::vector<nav::Action> drive(SimulatorAccess& sim) override;

 private:
  CueTable cues_;
  std::vector<FrontierExplorer> explorers_;
};

}  // namespace segnav::sim::env
