#include "models/rl/ppo.h"

#include "sims/core/check.h"

namespace segnav::models::rl {

Gae compute_gae(const torch::Tensor& rewards, const torch::Tensor& values, const torch::Tensor& dones,
                const torch::Tensor& last_value, float gamma, float tau) {
  const auto T = rewards.size(0);
  auto advantages = torch::zeros_like(rewards);
  auto next_value = last_value;
  auto next_advantage = torch::zeros_like(last_value);
  for (auto t = T - 1; t >= 0; --t) {
    auto not_done = 1 - dones[t];
    auto delta = rewards[t] + gamma * next_value * not_done - values[t];
    next_advantage = delta + gamma * tau * not_done * next_advantage;
    advantages[t] = next_advantage;
    next_value = values[t];
  }
  return {advantages, advantages + values};
}

PpoLoss ppo_loss(const torch::Tensor& logits, const torch::Tensor& values, const torch::Tensor& actions,
                 const torch::Tensor& old_log_probs, const torch::Tensor& advantages, const torch::Tensor& returns,
                 const policy::PpoConfig& config) {
  auto log_probs_all = torch::log_softmax(logits, 1);
  auto log_probs = log_probs_all.gather(1, actions.unsqueeze(1)).squeeze(1);
  auto ratio = torch::exp(log_probs - old_log_probs);
  auto surrogate = ratio * advantages;
  auto clipped = torch::clamp(ratio, 1 - config.clip, 1 + config.clip) * advantages;
  PpoLoss loss;
  loss.policy = -torch::min(surrogate, clipped).mean();
  loss.value = 0.5 * (returns - values).pow(2).mean();
  loss.entropy = -(log_probs_all.exp() * log_probs_all).sum(1).mean();
  loss.total = loss.policy + config.value_coef * loss.value - config.entropy_coef * loss.entropy;
  loss.clip_fraction = (ratio - 1).abs().gt(config.clip).to(torch::kFloat).mean().item<double>();
  return loss;
}

RolloutBuilder::RolloutBuilder(int T, int B, torch::Tensor state0) {
  rollout_.T = T;
  rollout_.B = B;
  rollout_.state0 = std::move(state0);
}

void RolloutBuilder::add_step(const policy::PolicyInput& in, torch::Tensor actions, torch::Tensor log_probs,
                              torch::Tensor values, torch::Tensor labels) {
  visual_.push_back(in.visual);
  category_.push_back(in.category);
  previous_.push_back(in.previous_action);
  starts_.push_back(in.episode_start);
  features_.push_back(in.features);
  actions_.push_back(std::move(actions));
  log_probs_.push_back(std::move(log_probs));
  values_.push_back(std::move(values));
  if (labels.defined()) labels_.push_back(std::move(labels));
}

void RolloutBuilder::add_outcome(const std::vector<float>& rewards, const std::vector<std::uint8_t>& dones,
                                 const torch::Device& device) {
  rewards_.push_back(torch::tensor(rewards).to(device));
  dones_.push_back(torch::tensor(std::vector<float>(dones.begin(), dones.end())).to(device));
}

Rollout RolloutBuilder::finish(torch::Tensor last_value) {
  SEGNAV_ASSERT(static_cast<int>(actions_.size()) == rollout_.T && rewards_.size() == actions_.size());
  rollout_.last_value = std::move(last_value);
  rollout_.steps = {torch::cat(visual_), torch::cat(category_), torch::cat(previous_), torch::cat(starts_),
                    torch::cat(features_)};
  rollout_.actions = torch::stack(actions_);
  rollout_.log_probs = torch::stack(log_probs_);
  rollout_.values = torch::stack(values_);
  rollout_.rewards = torch::stack(rewards_);
  rollout_.dones = torch::stack(dones_);
  if (!labels_.empty()) rollout_.labels = torch::stack(labels_);
  return std::move(rollout_);
}

Rollout Rollout::select_envs(const torch::Tensor& envs) const {
  Rollout r;
  r.T = T;
  r.B = static_cast<int>(envs.size(0));
  auto pick = [&](const torch::Tensor& x) {  // [T*B, ...] -> [T*b, ...]
    auto shape = x.sizes().vec();
    shape[0] = B;
    shape.insert(shape.begin(), T);
    auto y = x.view(shape).index_select(1, envs);
    auto out = y.sizes().vec();
    out.erase(out.begin());
    out[0] = T * r.B;
    return y.reshape(out);
  };
  r.steps = {pick(steps.visual), pick(steps.category), pick(steps.previous_action), pick(steps.episode_start),
             pick(steps.features)};
  r.state0 = state0.index_select(0, envs);
  auto cols = [&](const torch::Tensor& x) { return x.defined() ? x.index_select(1, envs) : x; };
  r.actions = cols(actions);
  r.log_probs = cols(log_probs);
  r.values = cols(values);
  r.rewards = cols(rewards);
  r.dones = cols(dones);
  r.labels = cols(labels);
  r.last_value = last_value.defined() ? last_value.index_select(0, envs) : last_value;
  return r;
}

namespace {

// Shared minibatch loop: `loss_of(minibatch rollout, logits, values, advantages, returns)`.
template <typename LossFn>
UpdateStats minibatch_loop(policy::RecurrentPolicy& policy, torch::optim::Optimizer& optimizer, const Rollout& rollout,
                           int epochs, int minibatches, const policy::PpoConfig& config, torch::Generator& generator,
                           const GradientAverager& average, LossFn&& loss_of) {
  auto gae = compute_gae(rollout.rewards, rollout.values, rollout.dones, rollout.last_value, config.gamma, config.tau);
  auto advantages = gae.advantages;
  advantages = (advantages - advantages.mean()) / (advantages.std() + 1e-5);
  const auto device = rollout.state0.device();
  auto params = policy.parameters();
  UpdateStats stats;
  int count = 0;
  for (int e = 0; e < epochs; ++e) {
    auto order = torch::randperm(rollout.B, generator, torch::TensorOptions().dtype(torch::kLong)).to(device);
    for (auto& envs : order.chunk(minibatches)) {
      auto mb = rollout.select_envs(envs);
      auto [logits, values] = policy.act_sequence(mb.steps, mb.state0, mb.T);
      auto adv = advantages.index_select(1, envs).reshape({-1});
      auto ret = gae.returns.index_select(1, envs).reshape({-1});
      UpdateStats s;
      auto loss = loss_of(mb, logits, values, adv, ret, s);
      optimizer.zero_grad();
      loss.backward();
      if (average) average(params);
      torch::nn::utils::clip_grad_norm_(params, config.max_grad_norm);
      optimizer.step();
      stats.total_loss += loss.template item<double>();
      stats.policy_loss += s.policy_loss;
      stats.value_loss += s.value_loss;
      stats.entropy += s.entropy;
      stats.clip_fraction += s.clip_fraction;
      stats.accuracy += s.accuracy;
      ++count;
    }
  }
  for (double* v : {&stats.total_loss, &stats.policy_loss, &stats.value_loss, &stats.entropy, &stats.clip_fraction,
                    &stats.accuracy})
    *v /= std::max(1, count);
  return stats;
}

}  // namespace

UpdateStats ppo_update(policy::RecurrentPolicy& policy, torch::optim::Optimizer& optimizer, const Rollout& rollout,
                       const policy::PpoConfig& config, torch::Generator& generator, const GradientAverager& average) {
  return minibatch_loop(policy, optimizer, rollout, config.epochs, config.minibatches, config, generator, average,
                        [&](const Rollout& mb, const torch::Tensor& logits, const torch::Tensor& values,
                            const torch::Tensor& adv, const torch::Tensor& ret, UpdateStats& s) {
                          auto l = ppo_loss(logits, values, mb.actions.reshape({-1}), mb.log_probs.reshape({-1}), adv,
                                            ret, config);
                          s.policy_loss = l.policy.item<double>();
                          s.value_loss = l.value.item<double>();
                          s.entropy = l.entropy.item<double>();
                          s.clip_fraction = l.clip_fraction;
                          return l.total;
                        });
}

UpdateStats bc_update(policy::RecurrentPolicy& policy, torch::optim::Optimizer& optimizer, const Rollout& rollout,
                      int epochs, int minibatches, float value_coef, const policy::PpoConfig& config,
                      torch::Generator& generator, const GradientAverager& average) {
  return minibatch_loop(policy, optimizer, rollout, epochs, minibatches, config, generator, average,
                        [&](const Rollout& mb, const torch::Tensor& logits, const torch::Tensor& values,
                            const torch::Tensor&, const torch::Tensor& ret, UpdateStats& s) {
                          auto labels = mb.labels.reshape({-1});
                          auto ce = torch::nn::functional::cross_entropy(logits, labels);
                          auto value = 0.5 * (ret - values).pow(2).mean();
                          s.policy_loss = ce.item<double>();
                          s.value_loss = value.item<double>();
                          auto lp = torch::log_softmax(logits, 1);
                          s.entropy = -(lp.exp() * lp).sum(1).mean().item<double>();
                          s.accuracy = logits.argmax(1).eq(labels).to(torch::kFloat).mean().item<double>();
                          return ce + value_coef * value;
                        });
}

}  // namespace segnav::models::rl
