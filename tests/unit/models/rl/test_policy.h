// Shared fixtures of the models tests: a tiny GoalReacher and random observation batches.
#pragma once

#include "models/policy/goalreacher.h"
#include "models/rl/ppo.h"

namespace segnav::models::testing {

inline policy::GoalReacherModelConfig tiny_model() {
  policy::GoalReacherModelConfig m;
  m.resolution = 16;
  m.base_channels = 4;
  m.compress_channels = 4;
  m.visual_dim = 16;
  m.hidden_size = 16;
  m.category_embedding = 4;
  m.action_embedding = 4;
  return m;
}

inline policy::PolicyInput random_input(int n, int resolution, std::uint64_t seed) {
  auto g = at::detail::createCPUGenerator(seed);
  auto visual = torch::rand({n, 2, resolution, resolution}, g);
  visual.select(1, 1).copy_(visual.select(1, 1).gt(0.7).to(torch::kFloat));
  return {visual, torch::randint(0, 40, {n}, g, torch::kLong), torch::randint(0, 5, {n}, g, torch::kLong),
          torch::rand({n}, g).lt(0.2).to(torch::kFloat), torch::rand({n, policy::kMaskFeatures}, g)};
}

// A rollout of T steps over B environments with random observations, actions and rewards, and
// values / log-probabilities from `net` (as collection would record them).
inline rl::Rollout random_rollout(policy::GoalReacherNetImpl& net, int T, int B, std::uint64_t seed) {
  torch::NoGradGuard no_grad;
  auto g = at::detail::createCPUGenerator(seed + 1);
  rl::Rollout r;
  r.T = T;
  r.B = B;
  r.steps = random_input(T * B, net.config().resolution, seed);
  r.state0 = torch::zeros({B, net.config().hidden_size});
  auto [logits, values] = net.act_sequence(r.steps, r.state0, T);
  r.actions = torch::randint(0, net.num_actions(), {T, B}, g, torch::kLong);
  r.labels = torch::randint(0, net.num_actions(), {T, B}, g, torch::kLong);
  r.log_probs = torch::log_softmax(logits, 1).gather(1, r.actions.reshape({-1, 1})).view({T, B});
  r.values = values.view({T, B});
  r.rewards = torch::randn({T, B}, g);
  r.dones = torch::rand({T, B}, g).lt(0.1).to(torch::kFloat);
  r.last_value = torch::zeros({B});
  return r;
}

inline std::vector<torch::Tensor> snapshot(torch::nn::Module& m) {
  std::vector<torch::Tensor> out;
  for (const auto& p : m.parameters()) out.push_back(p.detach().clone());
  return out;
}

}  // namespace segnav::models::testing
