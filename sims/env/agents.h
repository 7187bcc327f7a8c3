// Agents and the privilege boundary between them.
//
// The evaluator drives an Agent through drive(SimulatorAccess&). SimulatorAccess is the one door
// to the simulator's privileged state (poses, episodes, the shortest-path oracle, ground truth):
// only agents that are meant to read it hold one. A LearnedAgent cannot: it names the sensors it
// reads and gets act(observations) with those sensors and nothing else (drive() is final and hands
// it only that view; ground truth only where it declares it, privileged()). Oracles (the shortest-path follower, teachers, recorders, the wrappers that
// score predictions against ground truth) implement drive() themselves.
#pragma once

#include <memory>
#include <random>
#include <string>
#include <vector>

#include "sims/env/vector_env.h"

namespace segnav::sim::env {

// The privileged door: the vectorised environment, and the observations the agent stack is
// handed this step (the environment's, or a wrapper's transform of them).
class SimulatorAccess {
 public:
  explicit SimulatorAccess(VectorEnv& envs) : envs_(&envs), observations_(&envs.observations()) {}
  SimulatorAccess(VectorEnv& envs, const ObservationBatch& observations) : envs_(&envs), observations_(&observations) {}

  int size() const { return envs_->size(); }
  Environment& env(int i) { return envs_->env(i); }
  const ObservationBatch& observations() const { return *observations_; }
  // The same simulator with other observations (a wrapper's transform) for the agent it wraps.
  SimulatorAccess with_observations(const ObservationBatch& observations) const {
    return SimulatorAccess(*envs_, observations);
  }

 private:
  VectorEnv* envs_;
  const ObservationBatch* observations_;
};

class Agent {
 public:
  virtual ~Agent() = default;
  virtual std::string name() const = 0;
  // The sensors the environment must fill for this agent (and whatever it wraps); empty: the
  // task's default suite.
  virtual std::vector<std::string> sensors() const { return {}; }
  // One action per environment for the current step.
  virtual std::vector<nav::Action> drive(SimulatorAccess& sim) = 0;
};

// An agent that sees only its sensors: act() receives the observations of the sensors it names,
// episode starts and which environments are active, never the simulator.
class LearnedAgent : public Agent {
 public:
  std::vector<std::string> sensors() const override = 0;
  // The ground-truth sensors (SensorSpec::ground_truth) among sensors() the agent is built to read:
  // privileged inputs it declares, which its results must name. drive() refuses to hand it any
  // other ground truth, and never hands it the step's rewards, dones or outcomes.
  virtual std::vector<std::string> privileged() const { return {}; }
  virtual std::vector<nav::Action> act(const ObservationBatch& observations) = 0;
  std::vector<nav::Action> drive(SimulatorAccess& sim) final;
};

// Uniform random moves; reads no sensor.
class RandomAgent : public LearnedAgent {
 public:
  explicit RandomAgent(std::uint64_t seed, bool allow_look = false) : rng_(seed), allow_look_(allow_look) {}
  std::string name() const override { return "random"; }
  std::vector<std::string> sensors() const override { return {}; }
  std::vector<nav::Action> act(const ObservationBatch& observations) override;

 private:
  std::mt19937_64 rng_;
  bool allow_look_;
};

// The shortest-path follower: an oracle. `exploring`: the exploring oracle instead (it explores by
// its view until the goal has been in sight, Environment::exploring_oracle_action, which says
// what `stop_distance` does).
class ShortestPathAgent : public Agent {
 public:
  explicit ShortestPathAgent(bool exploring = false, float stop_distance = -1.f, bool viewing = false)
      : exploring_(exploring), stop_distance_(stop_distance), viewing_(viewing) {}
  std::string name() const override { return exploring_ ? "explorer" : viewing_ ? "spf-view" : "spf"; }
  std::vector<nav::Action> drive(SimulatorAccess& sim) override;

 private:
  bool exploring_;
  float stop_distance_;
  bool viewing_;  // Environment::viewing_oracle_action: turns to the goal before stopping
};

// "random", "spf", "spf-view" or "explorer"; throws segnav::Error naming the choices otherwise.
std::unique_ptr<Agent> make_baseline_agent(const std::string& name, std::uint64_t seed);

}  // namespace segnav::sim::env
