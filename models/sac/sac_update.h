// One SAC update (Haarnoja et al. 2018, with learned temperature; the embodiment paper's Eq. 1-3)
// and its pieces, each a function of its own so that tests check them against hand values.
#pragma once

#include <torch/torch.h>

#include "models/sac/sac_config.h"
#include "models/sac/sac_networks.h"

namespace segnav::models::sac {

// y = r + gamma (1 - done) (min(Q1', Q2') - alpha log pi(a'|o')), Eq. 1-2 with the twin minimum.
torch::Tensor soft_q_target(const torch::Tensor& reward, const torch::Tensor& done, const torch::Tensor& next_q1,
                            const torch::Tensor& next_q2, const torch::Tensor& next_log_prob, double alpha, double gamma);
// J(alpha) = -E[log alpha (log pi(a|o) + target_entropy)], log pi held fixed.
torch::Tensor temperature_loss(const torch::Tensor& log_alpha, const torch::Tensor& log_prob, double target_entropy);
// Eq. 3: E[alpha log pi(a|o) - min(Q1, Q2)(o, a)].
torch::Tensor actor_loss(const torch::Tensor& q1, const torch::Tensor& q2, const torch::Tensor& log_prob, double alpha);
// target <- tau source + (1 - tau) target, parameter by parameter (and buffers copied).
void polyak_update(torch::nn::Module& target, torch::nn::Module& source, double tau);

// DrQ's random shift (Kostrikov et al. 2020): each window of `frames` ([B, T, H, W, C], any
// dtype) moves by one (dy, dx) drawn uniformly from [-shift, shift]^2, the edge pixels repeated
// (the same as padding by `shift` with replication and cropping at random). shift 0: unchanged.
torch::Tensor random_shift(const torch::Tensor& frames, int shift);

// A replay batch: B transitions as windows of F + 1 frames, the observation being the first F and
// the next observation the last F (one frame is shared by all but one of each).
struct SacBatch {
  torch::Tensor frames;   // [B, F + 1, H, W, 3] uint8
  torch::Tensor sensors;  // [B, F + 1, S] float
  torch::Tensor actions;  // [B, 2] in [-1, 1]
  torch::Tensor reward;   // [B]
  torch::Tensor done;     // [B]: 1 where the episode ended (no bootstrap)
};

struct SacUpdateStats {
  double critic_loss = 0, actor_loss = 0, alpha_loss = 0, alpha = 0, entropy = 0, q = 0;
};

class SacLearner {
 public:
  SacLearner(const SacConfig& config, torch::Device device);
  SacModel& model() { return model_; }
  SacUpdateStats update(const SacBatch& batch);
  long long updates() const { return updates_; }
  void set_updates(long long n) { updates_ = n; }
  // The three optimisers' state (critic with encoder, actor, temperature), for a resume state.
  void save_optimizers(const std::string& path) const;
  void load_optimizers(const std::string& path);

 private:
  SacConfig config_;
  torch::Device device_;
  SacModel model_;
  std::unique_ptr<torch::optim::Adam> critic_opt_, actor_opt_, alpha_opt_;
  long long updates_ = 0;
  SacUpdateStats last_actor_;
};

}  // namespace segnav::models::sac
