// L-sTDE's navigation model (the L-sTDE paper, Sec. 4 and Fig. 2) and the observation encoder
// that feeds it. Per step the encoder turns the observations into
//   S: object-relation features per category (detected instances, area, bearing, distance),
//   G: the goal category (and the goal's own row of S),
//   w: the layout expectation of the layout estimator (Alg. 1), whose goal row gates S,
// with the depth image and GPS+compass; the network embeds them, runs a GRU and the actor and
// critic heads. The counterfactual a-bar = pi(A | do(S = s-bar, G = g-bar), Z) is the same
// network on inputs whose S and G are replaced (zero: what masked training sees; random); with
// model.layout_input, w's goal row is also an input of its own and stays factual as Z. The
// layout-free logits a_z-bar are the same network with w's goal row uniform and S, G factual.
#pragma once

#include <memory>
#include <optional>
#include <random>
#include <vector>

#include "models/lstde/layout_estimator.h"
#include "models/lstde/lstde_config.h"
#include "models/policy/policy.h"

namespace segnav::models::lstde {

inline constexpr int kObjectFeatures = 4;  // detected instances, area, bearing, distance
inline constexpr int kPoseFeatures = 4;    // GPS forward, left (/10 m), sin and cos of the heading

// The object-relation features S [N, K, 4] from the semantic ids [N, H, W] (uint8, K categories),
// depth in metres [N, H, W] and the per-category instance counts [N, K]: min(n, max_instances) /
// max_instances, area fraction, bearing (mask centroid across the image, -1 left .. 1 right) and
// mean depth on the mask / max_depth (1 where the category is not in view).
torch::Tensor object_relation_features(const torch::Tensor& semantic, const torch::Tensor& depth_m,
                                       const torch::Tensor& detections, int categories, float max_depth,
                                       int max_instances);

// The features row of PolicyInput for this model: [S (K*4) | w's goal row * K (K) | the goal's S row (4) |
// pose (4)]. S starts at 0.
struct FeatureLayout {
  int categories = 0;
  int goal_row() const { return categories * kObjectFeatures; }
  int goal_objects() const { return goal_row() + categories; }
  int pose() const { return goal_objects() + kObjectFeatures; }
  int size() const { return pose() + kPoseFeatures; }
};

// How a-bar's inputs replace S and G: zeros (S = 0, G = the null category, w uniform: what masked
// training sees) or random values in S's ranges and a random goal category. With
// model.layout_input, w keeps its factual value under either (it is Z, not S).
enum class Intervention { kZero, kRandom };
const char* intervention_name(Intervention i);
Intervention intervention_from_name(const std::string& name);  // "zero" | "random"; throws

// Per-environment layout estimators and the encoding of one step. Stateful: an episode start
// resets that environment's estimator; a step already seen (same pose cell) changes nothing.
class LstdeObservationEncoder {
 public:
  LstdeObservationEncoder(LstdeModelConfig model, LayoutPrior prior);

  struct Step {
    policy::PolicyInput input;                  // the factual inputs (masked where training masks)
    std::vector<double> gap;                    // per environment: D_Delta of this step
    std::vector<std::vector<double>> goal_row;  // per environment: w's goal row (K)
  };
  Step encode(const sim::env::ObservationBatch& obs, const torch::Device& device);

  // The inputs of a-bar: S and G of `fact` replaced.
  policy::PolicyInput counterfactual(const policy::PolicyInput& fact, Intervention how, torch::Generator& generator) const;
  // The inputs of a_z-bar = pi(A | S, G, do(Z = z-bar)): w's goal row of `fact` uniform, S and G
  // factual (the layout removed).
  policy::PolicyInput without_layout(const policy::PolicyInput& fact) const;

  // Training (setting III / II): each new episode of an environment is masked (zero intervention)
  // with probability p, drawn from a stream seeded by `seed`.
  void set_episode_masking(float p, std::uint64_t seed);
  // Training: each new episode of an environment runs without the layout (without_layout) with
  // probability p, drawn apart from the S and G masking.
  void set_layout_masking(float p, std::uint64_t seed);

  int categories() const { return prior_.categories; }
  FeatureLayout layout() const { return {prior_.categories}; }
  static std::vector<std::string> sensors();

 private:
  LstdeModelConfig model_;
  LayoutPrior prior_;
  std::vector<LayoutEstimator> estimators_;
  float mask_probability_ = 0, layout_mask_probability_ = 0;
  std::mt19937_64 mask_rng_, layout_mask_rng_;
  std::vector<char> masked_, layout_masked_;
};

class LstdeNetImpl : public policy::RecurrentPolicy {
 public:
  LstdeNetImpl(const LstdeModelConfig& config, LayoutPrior prior);

  std::string model_name() const override { return "lstde"; }
  int num_actions() const override { return config_.num_actions; }
  const LstdeModelConfig& config() const { return config_; }
  const LayoutPrior& prior() const { return prior_; }
  torch::Tensor initial_state(int batch, const torch::Device& device) const override;
  std::vector<std::string> sensors() const override { return LstdeObservationEncoder::sensors(); }
  // Through this network's own encoder (the training loop's door; agents keep encoders of their own).
  policy::PolicyInput make_input(const sim::env::ObservationBatch& obs, const torch::Device& device) const override;
  policy::PolicyOutput act(const policy::PolicyInput& input, const torch::Tensor& state) override;
  std::pair<torch::Tensor, torch::Tensor> act_sequence(const policy::PolicyInput& steps, const torch::Tensor& state,
                                                       int T) override;
  LstdeObservationEncoder& encoder() const { return *encoder_; }

 private:
  torch::Tensor embed(const policy::PolicyInput& input);

  LstdeModelConfig config_;
  LayoutPrior prior_;
  std::unique_ptr<LstdeObservationEncoder> encoder_;
  torch::nn::Sequential depth_encoder_{nullptr};
  torch::nn::Linear depth_fc_{nullptr}, object_fc_{nullptr}, layout_fc_{nullptr};
  torch::nn::Embedding category_{nullptr}, action_{nullptr};
  torch::nn::GRUCell gru_{nullptr};
  torch::nn::Linear actor_{nullptr}, critic_{nullptr};
};
TORCH_MODULE(LstdeNet);

}  // namespace segnav::models::lstde
