// Baseline agents over a vectorised environment: random, and the shortest-path follower (the
// oracle, which reads the environment's privileged state). Learned policies implement the same
// interface in models/.
#pragma once

#include <memory>
#include <random>
#include <string>
#include <vector>

#include "sims/env/vector_env.h"

namespace segnav::sim::env {

class Agent {
 public:
  virtual ~Agent() = default;
  virtual std::string name() const = 0;
  // One action per environment for the current observations.
  virtual std::vector<nav::Action> act(VectorEnv& envs, const ObservationBatch& observations) = 0;
};

class RandomAgent : public Agent {
 public:
  explicit RandomAgent(std::uint64_t seed, bool allow_look = false) : rng_(seed), allow_look_(allow_look) {}
  std::string name() const override { return "random"; }
  std::vector<nav::Action> act(VectorEnv& envs, const ObservationBatch& observations) override;

 private:
  std::mt19937_64 rng_;
  bool allow_look_;
};

class ShortestPathAgent : public Agent {
 public:
  std::string name() const override { return "spf"; }
  std::vector<nav::Action> act(VectorEnv& envs, const ObservationBatch& observations) override;
};

// "random" or "spf"; throws segnav::Error naming the choices otherwise.
std::unique_ptr<Agent> make_baseline_agent(const std::string& name, std::uint64_t seed);

}  // namespace segnav::sim::env
