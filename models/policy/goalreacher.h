// GoalReacher (SkillFusion's goal-reaching skill, the SegDT teacher): a small ResNet over depth and
// the ground-truth goal mask, goal-category and previous-action embeddings, a GRU, actor and
// critic heads. Also the segnav Agent that runs any RecurrentPolicy in the evaluator.
#pragma once

#include <memory>

#include "models/policy/goalreacher_config.h"
#include "models/policy/policy.h"
#include "sims/env/agents.h"

namespace segnav::models::policy {

inline constexpr int kCategoryVocabulary = 64;  // mpcat40 ids 0..41, with room
inline constexpr int kMaskFeatures = 5;         // area, centroid x, centroid y, mean and min depth on the mask

// The kMaskFeatures statistics of binary goal masks [B, H, W] (float) with depth in metres: area
// fraction, centroid x and y in [-1, 1], mean and min depth on the mask (max_depth when empty).
torch::Tensor goal_mask_statistics(const torch::Tensor& mask, const torch::Tensor& depth_m, float max_depth);

class GoalReacherNetImpl : public RecurrentPolicy {
 public:
  explicit GoalReacherNetImpl(const GoalReacherModelConfig& config);

  std::string model_name() const override { return "goalreacher"; }
  int num_actions() const override { return config_.num_actions; }
  const GoalReacherModelConfig& config() const { return config_; }
  torch::Tensor initial_state(int batch, const torch::Device& device) const override;
  std::vector<std::string> sensors() const override;
  std::vector<std::string> privileged_sensors() const override { return {"goal_mask"}; }  // unless a segmenter's replaces it
  PolicyInput make_input(const sim::env::ObservationBatch& obs, const torch::Device& device) const override;
  PolicyOutput act(const PolicyInput& input, const torch::Tensor& state) override;
  std::pair<torch::Tensor, torch::Tensor> act_sequence(const PolicyInput& steps, const torch::Tensor& state,
                                                       int T) override;

 private:
  torch::Tensor embed(const PolicyInput& input);  // [B, GRU input]
  std::pair<torch::Tensor, torch::Tensor> heads(const torch::Tensor& h);

  GoalReacherModelConfig config_;
  torch::nn::Sequential encoder_{nullptr};
  torch::nn::Linear visual_fc_{nullptr};
  torch::nn::Embedding category_{nullptr}, action_{nullptr};
  torch::nn::GRUCell gru_{nullptr};
  torch::nn::Linear actor_{nullptr}, critic_{nullptr};
};
TORCH_MODULE(GoalReacherNet);

// Runs a policy as a learned agent (it sees the policy's sensors only): keeps one recurrent state
// per environment, resets it at episode starts, picks the most likely action (or samples).
class PolicyAgent : public sim::env::LearnedAgent {
 public:
  // stop_confidence: see pick_actions.
  PolicyAgent(std::shared_ptr<RecurrentPolicy> policy, torch::Device device, bool sample = false,
              std::uint64_t seed = 0, std::string name = "", float stop_confidence = 0.f);
  std::string name() const override { return name_; }
  std::vector<std::string> sensors() const override { return policy_->sensors(); }
  std::vector<std::string> privileged() const override { return policy_->privileged_sensors(); }
  std::vector<sim::nav::Action> act(const sim::env::ObservationBatch& obs) override;

 private:
  std::shared_ptr<RecurrentPolicy> policy_;
  torch::Device device_;
  bool sample_;
  float stop_confidence_;
  torch::Generator generator_;
  std::string name_;
  torch::Tensor state_;
};

}  // namespace segnav::models::policy
