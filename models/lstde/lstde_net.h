// L-sTDE's navigation model (the L-sTDE paper, Sec. 4 and Fig. 2) and the observation encoder
// that feeds it. Per step the encoder turns the observations into
//   S: object-relation features per category (detected instances, area, bearing, distance),
//   G: the goal category (and the goal's own row of S),
//   w: the layout expectation of the layout estimator (Alg. 1), whose goal row gates S,
//   Z: the experience z ⊙ [w × g] (Alg. 3, line 7): S gated by w's goal row,
// with the depth image and GPS+compass; the network embeds them, runs a GRU and the actor and
// critic heads. The counterfactual a-bar = pi(A | do(S = s-bar, G = g-bar), Z = Z_{s,g}) (Alg. 3,
// line 9) is the same network on inputs whose S and G are replaced (zero: what masked training
// sees; random); with model.experience_path, Z is the fact's tensor, untouched. The layout-free
// logits a_z-bar are the same network with w's goal row uniform (and Z recomputed from it), S and
// G factual.
#pragma once

#include <memory>
#include <optional>
#include <random>
#include <vector>

#include "models/lstde/layout_estimator.h"
#include "models/lstde/lstde_config.h"
#include "models/policy/policy.h"
#include "sims/scene/categories.h"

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

// The categories left out of w's goal row with model.layout_objects_only: void and the twelve that
// the SegDT paper (Sec. 5.1) drops from its goals as stuff rather than objects. Each is seen in
// nearly every view, so its share of a goal's co-occurrence says nothing about where the goal is.
inline constexpr std::array<sim::CategoryId, 13> kStructuralCategories = {
    sim::category::kVoid,    sim::category::kCurtain, sim::category::kCeiling,   sim::category::kColumn,
    sim::category::kDoor,    sim::category::kFloor,   sim::category::kMisc,      sim::category::kObjects,
    sim::category::kStairs,  sim::category::kUnlabeled, sim::category::kWall,    sim::category::kWindow,
    sim::category::kPicture};

// The features row of PolicyInput for this model: [S (K*4) | w's goal row as a gate (K) | the goal's
// S row (4) | pose (4) | Z (K*4)]. S starts at 0. The gate is w's goal row scaled so that a uniform
// row is 1 on every category it covers.
struct FeatureLayout {
  int categories = 0;
  int goal_row() const { return categories * kObjectFeatures; }
  int goal_objects() const { return goal_row() + categories; }
  int pose() const { return goal_objects() + kObjectFeatures; }
  int experience() const { return pose() + kPoseFeatures; }
  int size() const { return experience() + categories * kObjectFeatures; }
};

// How a-bar's inputs replace S and G: zeros (S = 0, G = the null category: what masked training
// sees) or random values in S's ranges and a random goal category. With model.experience_path, w
// and Z keep their factual values under either (they are the experience, not S); without it the
// gate is made uniform unless model.layout_input keeps it.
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

  // The inputs of a-bar: S and G of `fact` replaced, its Z the same tensor values.
  policy::PolicyInput counterfactual(const policy::PolicyInput& fact, Intervention how, torch::Generator& generator) const;
  // The inputs of a_z-bar = pi(A | S, G, do(Z = z-bar)): w's goal row of `fact` uniform, S and G
  // factual (the layout removed), Z recomputed with that gate.
  policy::PolicyInput without_layout(const policy::PolicyInput& fact) const;

  // Training (setting III / II): each new episode of an environment is masked (zero intervention)
  // with probability p, drawn from a stream seeded by `seed`. Per episode, not per step: the
  // supplement masks S and G "as if pi and pi-bar are alternatively trained", and the agent runs
  // a-bar as pi-bar would, a whole episode on masked inputs with a recurrent state of its own
  // (LstdeAgent), so a masked episode trains the computation a-bar runs. Masking single steps
  // would train a state built from fact steps, which a-bar never has.
  void set_episode_masking(float p, std::uint64_t seed);
  // Training: each new episode of an environment runs without the layout (without_layout) with
  // probability p, drawn apart from the S and G masking.
  void set_layout_masking(float p, std::uint64_t seed);

  int categories() const { return prior_.categories; }
  FeatureLayout layout() const { return {prior_.categories}; }
  static std::vector<std::string> sensors();

  // The gate from w's goal row (K, sums to 1): row * K, or with model.layout_objects_only the
  // row renormalised over the non-structural categories, times their number (structural: 0).
  std::vector<float> gate(const std::vector<double>& goal_row) const;
  // The gate of a uniform goal row (an unknown goal, do(Z = z-bar)).
  std::vector<float> uniform_gate() const;
  // The categories the gate covers: K, or the non-structural ones with model.layout_objects_only.
  int object_count() const { return object_count_; }

 private:
  // Z = S ⊙ gate (S alone without model.layout_gating), written into rows' experience block.
  void write_experience(torch::Tensor& features) const;

  LstdeModelConfig model_;
  LayoutPrior prior_;
  int object_count_ = 0;  // object_count(), fixed by the config and the prior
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
  std::vector<std::string> privileged_sensors() const override { return {"semantic", "detections"}; }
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
  torch::nn::Linear depth_fc_{nullptr}, object_fc_{nullptr}, experience_fc_{nullptr}, layout_fc_{nullptr};
  torch::nn::Embedding category_{nullptr}, action_{nullptr};
  torch::nn::GRUCell gru_{nullptr};
  torch::nn::Linear actor_{nullptr}, critic_{nullptr};
};
TORCH_MODULE(LstdeNet);

}  // namespace segnav::models::lstde
