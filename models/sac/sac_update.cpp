#include "models/sac/sac_update.h"

#include <sstream>

#include "sims/core/atomic_file.h"
#include "sims/core/check.h"

namespace segnav::models::sac {

torch::Tensor soft_q_target(const torch::Tensor& reward, const torch::Tensor& done, const torch::Tensor& next_q1,
                            const torch::Tensor& next_q2, const torch::Tensor& next_log_prob, double alpha, double gamma) {
  const auto soft_value = torch::min(next_q1, next_q2) - alpha * next_log_prob;
  return reward + gamma * (1 - done) * soft_value;
}

torch::Tensor temperature_loss(const torch::Tensor& log_alpha, const torch::Tensor& log_prob, double target_entropy) {
  return -(log_alpha * (log_prob.detach() + target_entropy)).mean();
}

torch::Tensor actor_loss(const torch::Tensor& q1, const torch::Tensor& q2, const torch::Tensor& log_prob, double alpha) {
  return (alpha * log_prob - torch::min(q1, q2)).mean();
}

void polyak_update(torch::nn::Module& target, torch::nn::Module& source, double tau) {
  torch::NoGradGuard no_grad;
  auto t = target.parameters(), s = source.parameters();
  TORCH_CHECK(t.size() == s.size(), "polyak_update: the modules differ");
  for (std::size_t i = 0; i < t.size(); ++i) t[i].mul_(1 - tau).add_(s[i], tau);
  auto tb = target.buffers(), sb = source.buffers();
  for (std::size_t i = 0; i < tb.size() && i < sb.size(); ++i) tb[i].copy_(sb[i]);
}

torch::Tensor random_shift(const torch::Tensor& frames, int shift) {
  TORCH_CHECK(frames.dim() == 5, "random_shift: frames must be [B, T, H, W, C]");
  if (shift <= 0) return frames;
  const auto h = frames.size(2), w = frames.size(3);
  const auto offsets = torch::randint(-shift, shift + 1, {frames.size(0), 2}, torch::kLong);
  const auto rows = torch::arange(h, torch::kLong), cols = torch::arange(w, torch::kLong);
  std::vector<torch::Tensor> shifted;
  shifted.reserve(frames.size(0));
  for (std::int64_t b = 0; b < frames.size(0); ++b) {
    const auto dy = offsets[b][0].item<std::int64_t>(), dx = offsets[b][1].item<std::int64_t>();
    const auto r = (rows + dy).clamp(0, h - 1).to(frames.device()), c = (cols + dx).clamp(0, w - 1).to(frames.device());
    shifted.push_back(frames[b].index_select(1, r).index_select(2, c));
  }
  return torch::stack(shifted);
}

SacLearner::SacLearner(const SacConfig& config, torch::Device device)
    : config_(config), device_(device), model_(config.model, config.sensor_size(), config.sac.initial_alpha) {
  model_->to(device_);
  auto critic_params = model_->encoder->parameters();
  for (const auto& p : model_->critic->parameters()) critic_params.push_back(p);
  critic_opt_ = std::make_unique<torch::optim::Adam>(critic_params, torch::optim::AdamOptions(config.sac.critic_lr));
  actor_opt_ = std::make_unique<torch::optim::Adam>(model_->actor->parameters(), torch::optim::AdamOptions(config.sac.actor_lr));
  // SAC's reference implementation: the temperature's Adam with beta1 0.5 (SAC-AE keeps it).
  alpha_opt_ = std::make_unique<torch::optim::Adam>(std::vector<torch::Tensor>{model_->log_alpha},
                                                    torch::optim::AdamOptions(config.sac.alpha_lr).betas({0.5, 0.999}));
}

void SacLearner::save_optimizers(const std::string& path) const {
  torch::serialize::OutputArchive archive;
  const std::pair<const char*, torch::optim::Adam*> parts[] = {
      {"critic", critic_opt_.get()}, {"actor", actor_opt_.get()}, {"alpha", alpha_opt_.get()}};
  for (const auto& [name, opt] : parts) {
    torch::serialize::OutputArchive part;
    opt->save(part);
    archive.write(name, part);
  }
  std::ostringstream bytes;
  archive.save_to(bytes);
  write_file_atomically(path, bytes.str());
}

void SacLearner::load_optimizers(const std::string& path) {
  torch::serialize::InputArchive archive;
  try {
    archive.load_from(path);
    const std::pair<const char*, torch::optim::Adam*> parts[] = {
        {"critic", critic_opt_.get()}, {"actor", actor_opt_.get()}, {"alpha", alpha_opt_.get()}};
    for (const auto& [name, opt] : parts) {
      torch::serialize::InputArchive part;
      archive.read(name, part);
      opt->load(part);
    }
  } catch (const c10::Error& e) {
    throw Error(path + ": not SAC's optimiser state (" + std::string(e.what_without_backtrace()).substr(0, 200) + ")");
  }
}

SacUpdateStats SacLearner::update(const SacBatch& raw) {
  const int f = config_.model.frame_stack;
  const auto frames = random_shift(raw.frames, config_.sac.augment_shift).to(device_), sensors = raw.sensors.to(device_);
  const auto actions = raw.actions.to(device_), reward = raw.reward.to(device_), done = raw.done.to(device_);
  const auto obs_sensors = sensors.slice(1, 0, f).flatten(1), next_sensors = sensors.slice(1, 1, f + 1).flatten(1);
  const double alpha = model_->log_alpha.exp().item<double>();
  SacUpdateStats stats;

  // Critic (and encoder): one ResNet pass over the F + 1 frames of each window.
  const auto per_frame = model_->encoder->frame_features(frames);
  const auto features = model_->encoder->fuse(per_frame.slice(1, 0, f), obs_sensors);
  torch::Tensor target;
  {
    torch::NoGradGuard no_grad;
    const auto next_features = model_->encoder->fuse(per_frame.slice(1, 1, f + 1).detach(), next_sensors);
    const auto [next_action, next_log_prob] = model_->actor->sample(next_features);
    const auto target_features = model_->target_encoder->forward(frames.slice(1, 1, f + 1), next_sensors);
    const auto [tq1, tq2] = model_->target_critic->forward(target_features, next_action);
    target = soft_q_target(reward, done, tq1, tq2, next_log_prob, alpha, config_.sac.gamma);
  }
  const auto [q1, q2] = model_->critic->forward(features, actions);
  const auto critic_loss = torch::mse_loss(q1, target) + torch::mse_loss(q2, target);
  critic_opt_->zero_grad();
  critic_loss.backward();
  critic_opt_->step();
  stats.critic_loss = critic_loss.item<double>();
  stats.q = q1.mean().item<double>();

  // Actor and temperature, on the critic's features held fixed.
  if (updates_ % config_.sac.actor_every == 0) {
    const auto detached = features.detach();
    const auto [action, log_prob] = model_->actor->sample(detached);
    const auto [pq1, pq2] = model_->critic->forward(detached, action);
    const auto a_loss = actor_loss(pq1, pq2, log_prob, alpha);
    actor_opt_->zero_grad();
    a_loss.backward();
    actor_opt_->step();
    const auto t_loss = temperature_loss(model_->log_alpha, log_prob, config_.sac.resolved_target_entropy());
    alpha_opt_->zero_grad();
    t_loss.backward();
    alpha_opt_->step();
    last_actor_.actor_loss = a_loss.item<double>();
    last_actor_.alpha_loss = t_loss.item<double>();
    last_actor_.entropy = -log_prob.mean().item<double>();
  }
  stats.actor_loss = last_actor_.actor_loss;
  stats.alpha_loss = last_actor_.alpha_loss;
  stats.entropy = last_actor_.entropy;
  stats.alpha = model_->log_alpha.exp().item<double>();

  if (updates_ % config_.sac.target_every == 0) {
    polyak_update(*model_->target_critic, *model_->critic, config_.sac.tau);
    polyak_update(*model_->target_encoder, *model_->encoder, config_.sac.tau);
  }
  ++updates_;
  return stats;
}

}  // namespace segnav::models::sac
