// The layout-guided exploring oracle: a teacher that has learnt where things stand. Until the
// goal has been in view it heads for the objects the layout prior ties to the goal (a chest of
// drawers when it looks for a bed, a towel or a shower for a toilet), one category at a time, the
// strongest tie in its view first; with no untried cue in view it explores as the exploring oracle
// does (Environment::exploring_oracle_action), and once the goal has been in view it follows the
// shortest path. Its labels are a function of what the agent sees and of the goal, so a learner
// can clone them; in an apartment whose layout breaks the prior (the atypical scene sets) the
// cues lead it to the wrong room: a teacher whose experience atypical layouts can mislead.
#pragma once

#include <span>
#include <vector>

#include "sims/env/agents.h"

namespace segnav::sim::env {

// One environment's teacher; it keeps which cue categories it has walked up to this episode.
class CueExplorer {
 public:
  // `cues[c]` > 0: category c is a cue for the episode's goal (a larger weight is tried first);
  // its size is the number of categories. The explorer notices a new episode by the environment's
  // step count and starts afresh.
  nav::Action next_action(Environment& env, std::span<const float> cues, float stop_distance = -1.f);

 private:
  void start_episode(std::size_t categories);
  int last_steps_ = -1;
  bool goal_seen_ = false;
  std::vector<char> tried_;  // cue categories walked up to (or given up) this episode
  int pursued_ = -1, pursuit_steps_ = 0;
};

// The per-goal cue table: cues[g][c] > 0 where category c is a cue for goal category g.
using CueTable = std::vector<std::vector<float>>;

// The row of `goal`; throws segnav::Error naming `agent` when the table has none.
std::span<const float> goal_cues(const CueTable& cues, int goal, const std::string& agent);

// The layout-guided exploring oracle as an agent (evaluation, the experiment's teacher row).
class CueExplorerAgent : public Agent {
 public:
  explicit CueExplorerAgent(CueTable cues, float stop_distance = -1.f);
  std::string name() const override { return "layout-explorer"; }
  std::vector<nav::Action> drive(SimulatorAccess& sim) override;

 private:
  CueTable cues_;
  float stop_distance_;
  std::vector<CueExplorer> explorers_;
};

}  // namespace segnav::sim::env
