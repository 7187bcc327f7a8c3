#include "sims/env/agents.h"

#include <algorithm>

#include "sims/core/check.h"
#include "sims/env/frontier_explorer.h"

namespace segnav::sim::env {

std::vector<nav::Action> LearnedAgent::drive(SimulatorAccess& sim) {
  auto view = sim.observations().select(sensors(), "agent '" + name() + "'");
  const auto declared = privileged();
  for (const auto& [sensor, buffer] : view.sensors)
    SEGNAV_CHECK(!buffer.spec().ground_truth || std::find(declared.begin(), declared.end(), sensor) != declared.end(),
                 "agent '" + name() + "' reads the ground-truth sensor '" + sensor +
                     "' without declaring it a privileged input (LearnedAgent::privileged)");
  view.reward.clear();  // what the task scores is not an observation
  view.done.clear();
  view.outcome.clear();
  auto actions = act(view);
  SEGNAV_CHECK(static_cast<int>(actions.size()) == sim.size(), "agent '" + name() + "' gave " +
                                                                   std::to_string(actions.size()) + " actions for " +
                                                                   std::to_string(sim.size()) + " environments");
  return actions;
}

std::vector<nav::Action> RandomAgent::act(const ObservationBatch& observations) {
  // Stop rarely, as a random agent in Habitat's baselines: uniform over the moves, 2% stop.
  std::vector<nav::Action> actions(static_cast<std::size_t>(observations.envs));
  const int moves = allow_look_ ? 5 : 3;
  for (auto& a : actions)
    a = (rng_() % 50 == 0) ? nav::Action::kStop : static_cast<nav::Action>(1 + rng_() % static_cast<unsigned>(moves));
  return actions;
}

std::vector<nav::Action> ShortestPathAgent::drive(SimulatorAccess& sim) {
  std::vector<nav::Action> actions(static_cast<std::size_t>(sim.size()));
  for (int i = 0; i < sim.size(); ++i)
    actions[static_cast<std::size_t>(i)] = sim.env(i).idle()  ? nav::Action::kStop
                                           : exploring_       ? sim.env(i).exploring_oracle_action(stop_distance_)
                                           : viewing_         ? sim.env(i).viewing_oracle_action()
                                                              : sim.env(i).oracle_action();
  return actions;
}

std::unique_ptr<Agent> make_baseline_agent(const std::string& name, std::uint64_t seed) {
  if (name == "random") return std::make_unique<RandomAgent>(seed);
  if (name == "spf") return std::make_unique<ShortestPathAgent>();
  if (name == "explorer") return std::make_unique<ShortestPathAgent>(true);
  if (name == "spf-view") return std::make_unique<ShortestPathAgent>(false, -1.f, true);
  if (name == "frontier-explorer") return std::make_unique<FrontierExplorerAgent>();
  throw Error("unknown agent '" + name + "': use spf, spf-view, explorer, frontier-explorer or random");
}

}  // namespace segnav::sim::env
