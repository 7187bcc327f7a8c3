// The L-sTDE agent (the L-sTDE paper, supplementary Alg. 3): per step the layout estimator's gap
// D, the fact logits a = pi(A | S, G, Z) and the counterfactual logits a-bar = pi(A | do(S = s-bar,
// G = g-bar), Z), from the same network (settings I, III) or a separately trained one (II), each
// with a recurrent state of its own; it navigates with a, with a-bar, with
// sTDE(a) = a - ReLU(D - epsilon) * a-bar (or the other forms below), or with the layout-free
// logits a_z-bar. A learned agent: it reads its sensors only.
#pragma once

#include <limits>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "models/lstde/lstde_net.h"
#include "models/seg/segmenter_trainer.h"
#include "sims/env/agents.h"

namespace segnav::models::lstde {

// kLayoutFree navigates with a_z-bar = pi(A | S, G, do(Z = z-bar)), the fact model with w's goal
// row uniform: what the policy does without the layout.
enum class Navigate { kFact, kCounterfactual, kStde, kLayoutFree };
const char* navigate_name(Navigate n);
Navigate navigate_from_name(const std::string& name);  // "a" | "abar" | "stde" | "a-nolayout"; throws segnav::Error

// How sTDE combines a and a-bar, with the weight s = min(ReLU(D - epsilon), max weight):
// - kPaper: a - s * a-bar, the paper's Alg. 3, line 9 (no cap unless one is given).
// - kReleased: (1 + s) * a - s * a-bar = a + s * (a - a-bar), the form the authors' released
//   evaluation code runs, with s capped at 0.8 there. It pushes a away from a-bar; where a and
//   a-bar agree it leaves a's choice alone, where the paper's form with s > 1 reverses it.
// - kLayout: a - s * (a - a_z-bar), with a_z-bar the layout-free logits (Navigate::kLayoutFree) in
//   place of a-bar and s capped at 1: it removes the share s of the layout's total effect a - a_z-bar,
//   down to the layout-free policy where the gap is large. Not in the paper: the paper subtracts
//   a-bar, the layout acting alone; this subtracts what the layout adds to the factual policy.
enum class StdeForm { kPaper, kReleased, kLayout };
const char* stde_form_name(StdeForm f);
StdeForm stde_form_from_name(const std::string& name);  // "paper" | "released" | "layout"; throws segnav::Error

// Whether navigating so runs a_z-bar (the layout-free logits) rather than a-bar.
inline bool runs_layout_free(Navigate navigate, StdeForm form) {
  return navigate == Navigate::kLayoutFree || (navigate == Navigate::kStde && form == StdeForm::kLayout);
}

// The released code's cap on s (its scale_max; the L-sTDE paper's public implementation).
inline constexpr double kReleasedMaxWeight = 0.8;
// The cap a form uses when none is given: none for kPaper, kReleasedMaxWeight for kReleased, 1
// for kLayout (all of the layout's effect).
double default_max_weight(StdeForm f);

// sTDE on rows of logits [B, A] with gaps [B]; max_weight caps s (infinity: no cap). For kLayout,
// `counterfactual` is a_z-bar.
torch::Tensor stde_logits(const torch::Tensor& fact, const torch::Tensor& counterfactual, const torch::Tensor& gap,
                          double epsilon, StdeForm form = StdeForm::kPaper,
                          double max_weight = std::numeric_limits<double>::infinity());

// The paper's threshold (the L-sTDE paper, Sec. 5: epsilon = 2 in the main experiments).
inline constexpr double kDefaultEpsilon = 2.0;

struct LstdeAgentOptions {
  Navigate navigate = Navigate::kFact;
  Intervention intervention = Intervention::kZero;
  double epsilon = kDefaultEpsilon;
  StdeForm stde_form = StdeForm::kPaper;
  std::optional<double> max_weight;       // cap on sTDE's weight; empty: the form's own
  double effective_max_weight() const { return max_weight.value_or(default_max_weight(stde_form)); }
  std::string counterfactual_checkpoint;  // setting II: pi-bar; empty: a-bar from the fact model
  std::string device = "cpu";
  std::uint64_t seed = 1;                 // the random intervention's stream
  // Sample each action from the softmax of the logits it navigates with (after sTDE), as the
  // training rollouts act; false: the most likely action. The draws have a stream of their own,
  // apart from do random's.
  bool sample = false;
  // Detections n^t and S from this segmenter's masks on RGB (--detections predicted): each
  // 4-connected region of a category with at least kDetectionMinPixels pixels is an instance.
  // Empty: the ground-truth semantic and detections sensors.
  std::string segmenter;
  // Run a-bar every step even where it does not steer (navigating with a or a_z-bar), so that its
  // action distribution can be shown beside a's (the live layout panel).
  bool watch_counterfactual = false;
};

// What the agent read of the layout this step, per environment (the live layout panel).
struct LayoutReading {
  double gap = 0;                // D_Delta
  std::vector<double> goal_row;  // w's goal row (K, sums to 1)
  bool stde_active = false;      // navigating with sTDE and D > epsilon
  // softmax over the actions (stop, forward, left, right) of a and of a-bar; a-bar's is empty where
  // it was not run this step (see LstdeAgentOptions::watch_counterfactual)
  std::vector<double> fact_probs, counterfactual_probs;
};

class LstdeAgent : public sim::env::LearnedAgent {
 public:
  LstdeAgent(LstdeNet fact, LstdeNet counterfactual, LstdeAgentOptions options);
  std::string name() const override { return "lstde"; }
  // The encoder's sensors, or with a segmenter RGB instead of the ground-truth semantics and detections.
  std::vector<std::string> sensors() const override;
  // The ground-truth semantics and detections, unless the segmenter's replace them.
  std::vector<std::string> privileged() const override;
  std::vector<sim::nav::Action> act(const sim::env::ObservationBatch& obs) override;

  const std::vector<LayoutReading>& layout() const { return layout_; }
  // Mean D over every active environment step so far, and how many steps had sTDE active.
  double mean_gap() const { return steps_ ? gap_sum_ / static_cast<double>(steps_) : 0.0; }
  long long steps() const { return steps_; }
  long long stde_active_steps() const { return active_steps_; }
  const LstdeAgentOptions& options() const { return options_; }

 private:
  // obs with semantic and detections made from the segmenter's prediction on its RGB.
  const sim::env::ObservationBatch& with_predicted_semantics(const sim::env::ObservationBatch& obs);

  LstdeNet fact_, counterfactual_;  // counterfactual_ may be fact_ itself
  std::shared_ptr<seg::Segmenter> segmenter_;
  sim::env::ObservationBatch predicted_;
  LstdeAgentOptions options_;
  torch::Device device_;
  LstdeObservationEncoder encoder_;
  torch::Generator generator_, action_generator_;
  torch::Tensor fact_state_, counterfactual_state_, layout_free_state_;
  std::vector<LayoutReading> layout_;
  double gap_sum_ = 0;
  long long steps_ = 0, active_steps_ = 0;
};

// A training checkpoint's weights, config and metrics without the optimiser state (the shipped form).
void export_lstde(const std::string& checkpoint, const std::string& out);

// An L-sTDE network from its checkpoint (eval mode, on `device`).
LstdeNet load_lstde_net(const std::string& checkpoint, const std::string& device);
std::unique_ptr<LstdeAgent> load_lstde_agent(const std::string& checkpoint, const LstdeAgentOptions& options);

}  // namespace segnav::models::lstde
