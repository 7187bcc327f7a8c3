// PPO with GAE and behaviour cloning over recurrent rollouts: the advantage/return maths, the
// clipped surrogate loss, and the minibatch updates over whole environment sequences (the state
// at the rollout start is stored; the policy resets it at episode starts). Plain tensors in and
// out; gradients are averaged across ranks through the optional GradientAverager before a step.
#pragma once

#include <functional>

#include "models/policy/goalreacher_config.h"
#include "models/policy/policy.h"

namespace segnav::models::rl {

// rewards, values, dones: [T, B]; dones[t] = 1 when action t ended its episode (so the value
// after it is not bootstrapped); last_value: [B], the value of the observation after step T-1.
struct Gae {
  torch::Tensor advantages, returns;  // [T, B]
};
Gae compute_gae(const torch::Tensor& rewards, const torch::Tensor& values, const torch::Tensor& dones,
                const torch::Tensor& last_value, float gamma, float tau);

struct PpoLoss {
  torch::Tensor total, policy, value, entropy;
  double clip_fraction = 0;
};
// Clipped surrogate: -min(r·A, clip(r, 1±ε)·A), r = exp(logπ - logπ_old); value 0.5·(R - V)²;
// total = policy + value_coef·value - entropy_coef·entropy. Inputs are flat [n] (logits [n, A]).
PpoLoss ppo_loss(const torch::Tensor& logits, const torch::Tensor& values, const torch::Tensor& actions,
                 const torch::Tensor& old_log_probs, const torch::Tensor& advantages, const torch::Tensor& returns,
                 const policy::PpoConfig& config);

// One rollout of T steps from B environments, time-major.
struct Rollout {
  int T = 0, B = 0;
  policy::PolicyInput steps;  // [T*B, ...]
  torch::Tensor state0;       // [B, S]
  torch::Tensor actions, log_probs, values, rewards, dones, labels;  // [T, B]; labels: teacher actions
  torch::Tensor last_value;   // [B]
  Rollout select_envs(const torch::Tensor& envs) const;
};

// Builds a Rollout step by step: each step's policy input with the actions taken, their
// log-probabilities and the critic's values (and the teacher's labels, for behaviour cloning), then
// the rewards and dones the environments returned; `finish` stacks them time-major.
class RolloutBuilder {
 public:
  RolloutBuilder(int T, int B, torch::Tensor state0);
  void add_step(const policy::PolicyInput& in, torch::Tensor actions, torch::Tensor log_probs, torch::Tensor values,
                torch::Tensor labels = {});
  void add_outcome(const std::vector<float>& rewards, const std::vector<std::uint8_t>& dones, const torch::Device& device);
  Rollout finish(torch::Tensor last_value);

 private:
  Rollout rollout_;
  std::vector<torch::Tensor> visual_, category_, previous_, starts_, features_;
  std::vector<torch::Tensor> actions_, log_probs_, values_, labels_, rewards_, dones_;
};

struct UpdateStats {
  double total_loss = 0, policy_loss = 0, value_loss = 0, entropy = 0, clip_fraction = 0;
  double accuracy = 0;  // behaviour cloning: agreement with the teacher's labels
};

// Averages gradients across data-parallel ranks (a no-op when null).
using GradientAverager = std::function<void(const std::vector<torch::Tensor>& parameters)>;

UpdateStats ppo_update(policy::RecurrentPolicy& policy, torch::optim::Optimizer& optimizer, const Rollout& rollout,
                       const policy::PpoConfig& config, torch::Generator& generator,
                       const GradientAverager& average = {});

// Cross-entropy against rollout.labels (+ value regression to the GAE returns, so that the critic
// is ready for PPO), same minibatching and gradient clipping as PPO.
UpdateStats bc_update(policy::RecurrentPolicy& policy, torch::optim::Optimizer& optimizer, const Rollout& rollout,
                      int epochs, int minibatches, float value_coef, const policy::PpoConfig& config,
                      torch::Generator& generator, const GradientAverager& average = {});

}  // namespace segnav::models::rl
