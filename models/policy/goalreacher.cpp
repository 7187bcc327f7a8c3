#include "models/policy/goalreacher.h"

#include "models/core/conv_blocks.h"
#include "models/core/sensor_tensor.h"
#include "sims/core/check.h"

namespace segnav::models::policy {
namespace {

using core::add_down_stage;

}  // namespace

torch::Tensor goal_mask_statistics(const torch::Tensor& mask, const torch::Tensor& depth_m, float max_depth) {
  const auto H = mask.size(1), W = mask.size(2);
  auto area = mask.sum({1, 2});
  auto denom = area.clamp_min(1.f);
  auto cx = (mask * torch::linspace(-1, 1, W, mask.options()).view({1, 1, W})).sum({1, 2}) / denom;
  auto cy = (mask * torch::linspace(-1, 1, H, mask.options()).view({1, H, 1})).sum({1, 2}) / denom;
  auto far = torch::full_like(area, max_depth);
  auto mean_depth = torch::where(area.gt(0), (mask * depth_m).sum({1, 2}) / denom, far);
  auto min_depth = torch::where(mask.gt(0), depth_m, torch::full_like(depth_m, max_depth)).flatten(1).amin(1);
  return torch::stack({area / static_cast<float>(H * W), cx, cy, mean_depth, min_depth}, 1);
}

PolicyInput PolicyInput::index(const torch::Tensor& rows) const {
  return {visual.index_select(0, rows), category.index_select(0, rows), previous_action.index_select(0, rows),
          episode_start.index_select(0, rows), features.index_select(0, rows)};
}

PolicyInput PolicyInput::to(const torch::Device& device) const {
  return {visual.to(device), category.to(device), previous_action.to(device), episode_start.to(device),
          features.to(device)};
}

std::pair<torch::Tensor, torch::Tensor> RecurrentPolicy::act_sequence(const PolicyInput& steps,
                                                                      const torch::Tensor& state, int T) {
  const auto B = steps.visual.size(0) / T;
  std::vector<torch::Tensor> logits, values;
  auto h = state;
  for (int t = 0; t < T; ++t) {
    auto rows = torch::arange(t * B, (t + 1) * B, torch::TensorOptions().dtype(torch::kLong).device(state.device()));
    auto out = act(steps.index(rows), h);
    logits.push_back(out.logits);
    values.push_back(out.value);
    h = out.state;
  }
  return {torch::cat(logits), torch::cat(values)};
}

GoalReacherNetImpl::GoalReacherNetImpl(const GoalReacherModelConfig& config) : config_(config) {
  config_.validate();
  const int c = config_.base_channels, in = config_.use_rgb ? 5 : 2;
  torch::nn::Sequential enc;
  add_down_stage(enc, in, c);
  add_down_stage(enc, c, 2 * c);
  add_down_stage(enc, 2 * c, 4 * c);
  enc->push_back(torch::nn::Conv2d(torch::nn::Conv2dOptions(4 * c, config_.compress_channels, 1)));
  enc->push_back(torch::nn::Functional(torch::relu));
  enc->push_back(torch::nn::Flatten());
  encoder_ = register_module("encoder", enc);
  const int side = config_.resolution / 8;
  visual_fc_ = register_module("visual_fc", torch::nn::Linear(config_.compress_channels * side * side, config_.visual_dim));
  category_ = register_module("category", torch::nn::Embedding(kCategoryVocabulary, config_.category_embedding));
  action_ = register_module("previous_action", torch::nn::Embedding(sim::nav::kActionCount + 1, config_.action_embedding));
  const int gru_in = config_.visual_dim + config_.category_embedding + config_.action_embedding +
                     (config_.mask_features ? kMaskFeatures : 0);
  gru_ = register_module("gru", torch::nn::GRUCell(gru_in, config_.hidden_size));
  actor_ = register_module("actor", torch::nn::Linear(config_.hidden_size, config_.num_actions));
  critic_ = register_module("critic", torch::nn::Linear(config_.hidden_size, 1));
  torch::NoGradGuard no_grad;
  actor_->weight.mul_(0.01);  // near-uniform initial action distribution (PPO practice)
  actor_->bias.zero_();
}

torch::Tensor GoalReacherNetImpl::initial_state(int batch, const torch::Device& device) const {
  return torch::zeros({batch, config_.hidden_size}, torch::TensorOptions().device(device));
}

std::vector<std::string> GoalReacherNetImpl::sensors() const {
  std::vector<std::string> names{"depth", "goal_mask", "goal_category", "previous_action"};
  if (config_.use_rgb) names.push_back("rgb");
  return names;
}

PolicyInput GoalReacherNetImpl::make_input(const sim::env::ObservationBatch& obs, const torch::Device& device) const {
  const long N = obs.envs, H = obs.height, W = obs.width;
  auto depth = sensor_tensor(obs, "depth").view({N, 1, H, W}).div(config_.max_depth).clamp(0, 1);
  auto mask = sensor_tensor(obs, "goal_mask").view({N, 1, H, W}).to(torch::kFloat);
  std::vector<torch::Tensor> channels{depth, mask};
  if (config_.use_rgb)
    channels.push_back(sensor_tensor(obs, "rgb").permute({0, 3, 1, 2}).to(torch::kFloat).div(255.f));
  auto visual = torch::cat(channels, 1);
  // Goal-mask statistics at the full observation resolution, depths in metres (a 10 cm change is
  // what separates stopping in the success radius from stopping short): where the goal is and how
  // far, cheap cues for steering and stopping that the encoder would otherwise have to discover.
  auto features = goal_mask_statistics(mask.squeeze(1), depth.squeeze(1) * config_.max_depth, config_.max_depth);
  if (H != config_.resolution || W != config_.resolution)
    visual = torch::adaptive_avg_pool2d(visual, {config_.resolution, config_.resolution});
  auto category = sensor_tensor(obs, "goal_category").view({N}).to(torch::kLong).clamp(0, kCategoryVocabulary - 1);
  auto prev = sensor_tensor(obs, "previous_action").view({N}).to(torch::kLong);
  auto start = prev.lt(0).to(torch::kFloat);
  prev = (prev + 1).clamp(0, sim::nav::kActionCount);
  return PolicyInput{visual.contiguous(), category, prev, start, features}.to(device);
}

torch::Tensor GoalReacherNetImpl::embed(const PolicyInput& input) {
  std::vector<torch::Tensor> parts{torch::relu(visual_fc_(encoder_->forward(input.visual))), category_(input.category),
                                   action_(input.previous_action)};
  if (config_.mask_features) parts.push_back(input.features);
  return torch::cat(parts, 1);
}

std::pair<torch::Tensor, torch::Tensor> GoalReacherNetImpl::heads(const torch::Tensor& h) {
  return {actor_(h), critic_(h).squeeze(1)};
}

PolicyOutput GoalReacherNetImpl::act(const PolicyInput& input, const torch::Tensor& state) {
  auto h = state * (1 - input.episode_start).unsqueeze(1);
  h = gru_(embed(input), h);
  auto [logits, value] = heads(h);
  return {logits, value, h};
}

void check_stop_confidence(float stop_confidence, const std::string& what) {
  SEGNAV_CHECK(stop_confidence >= 0.f && stop_confidence <= 1.f,
               what + ": a probability in [0, 1], not " + std::to_string(stop_confidence));
}

std::vector<sim::nav::Action> pick_actions(const torch::Tensor& logits, bool sample, torch::Generator& generator,
                                           float stop_confidence) {
  check_stop_confidence(stop_confidence);
  const auto probs = sample || stop_confidence > 0.f ? torch::softmax(logits, 1).cpu() : torch::Tensor();
  auto picks = sample ? torch::multinomial(probs, 1, false, generator).squeeze(1) : logits.argmax(1).cpu();
  if (stop_confidence > 0.f) {
    constexpr int kStopIndex = static_cast<int>(sim::nav::Action::kStop);
    static_assert(kStopIndex == 0, "the other actions are the columns after stop's");
    const auto others = probs.slice(1, 1);
    const auto other = (sample ? torch::multinomial(others, 1, false, generator).squeeze(1) : others.argmax(1)) + 1;
    const auto unsure = stop_confidence >= 1.f ? torch::ones_like(picks, torch::kBool)
                                               : probs.select(1, kStopIndex).lt(stop_confidence);
    picks = torch::where(picks.eq(kStopIndex) & unsure, other, picks);
  }
  picks = picks.contiguous();
  const auto* index = picks.data_ptr<std::int64_t>();
  std::vector<sim::nav::Action> actions;
  for (std::int64_t i = 0; i < picks.size(0); ++i) actions.push_back(to_action(static_cast<int>(index[i])));
  return actions;
}

torch::Tensor unroll_gru(torch::nn::GRUCell& gru, const torch::Tensor& x, const torch::Tensor& starts,
                         const torch::Tensor& state, int T) {
  const auto B = state.size(0);
  SEGNAV_ASSERT(x.size(0) == T * B);
  auto steps = x.view({T, B, -1});
  auto resets = starts.view({T, B, 1});
  std::vector<torch::Tensor> hs;
  auto h = state;
  for (int t = 0; t < T; ++t) {
    h = gru->forward(steps[t], h * (1 - resets[t]));
    hs.push_back(h);
  }
  return torch::cat(hs);
}

std::pair<torch::Tensor, torch::Tensor> GoalReacherNetImpl::act_sequence(const PolicyInput& steps,
                                                                         const torch::Tensor& state, int T) {
  return heads(unroll_gru(gru_, embed(steps), steps.episode_start, state, T));
}

PolicyAgent::PolicyAgent(std::shared_ptr<RecurrentPolicy> policy, torch::Device device, bool sample,
                         std::uint64_t seed, std::string name, float stop_confidence)
    : policy_(std::move(policy)),
      device_(device),
      sample_(sample),
      stop_confidence_(stop_confidence),
      generator_(at::detail::createCPUGenerator(seed)),
      name_(name.empty() ? policy_->model_name() : std::move(name)) {}

std::vector<sim::nav::Action> PolicyAgent::act(const sim::env::ObservationBatch& obs) {
  torch::NoGradGuard no_grad;
  if (!state_.defined() || state_.size(0) != obs.envs) state_ = policy_->initial_state(obs.envs, device_);
  auto out = policy_->act(policy_->make_input(obs, device_), state_);
  state_ = out.state;
  return pick_actions(out.logits, sample_, generator_, stop_confidence_);
}

}  // namespace segnav::models::policy
