#include "sims/env/agents.h"

#include "sims/core/check.h"

namespace segnav::sim::env {

std::vector<nav::Action> RandomAgent::act(VectorEnv& envs, const ObservationBatch&) {
  // Stop rarely, as a random agent in Habitat's baselines: uniform over the moves, 2% stop.
  std::vector<nav::Action> actions(static_cast<std::size_t>(envs.size()));
  const int moves = allow_look_ ? 5 : 3;
  for (auto& a : actions)
    a = (rng_() % 50 == 0) ? nav::Action::kStop : static_cast<nav::Action>(1 + rng_() % static_cast<unsigned>(moves));
  return actions;
}

std::vector<nav::Action> ShortestPathAgent::act(VectorEnv& envs, const ObservationBatch&) {
  std::vector<nav::Action> actions(static_cast<std::size_t>(envs.size()));
  for (int i = 0; i < envs.size(); ++i)
    actions[static_cast<std::size_t>(i)] = envs.env(i).idle() ? nav::Action::kStop : envs.env(i).oracle_action();
  return actions;
}

std::unique_ptr<Agent> make_baseline_agent(const std::string& name, std::uint64_t seed) {
  if (name == "random") return std::make_unique<RandomAgent>(seed);
  if (name == "spf") return std::make_unique<ShortestPathAgent>();
  throw Error("unknown agent '" + name + "': use spf or random");
}

}  // namespace segnav::sim::env
