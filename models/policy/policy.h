// The policy interface every segnav agent implements (GoalReacher now; SegDT, L-sTDE and SAC
// later), and the observation tensors it reads. A policy maps a batch of observations and its
// recurrent state to action logits, a value and the next state; the evaluator, the trainers and
// the dashboard see only this. Tensors live on the policy's device; the device is a parameter.
#pragma once

#include <torch/torch.h>

#include "sims/env/observations.h"

namespace segnav::models::policy {

// One step of observations for B environments, as tensors.
struct PolicyInput {
  torch::Tensor visual;           // [B, C, R, R] float: depth / max_depth, goal mask (, rgb / 255)
  torch::Tensor category;         // [B] int64: goal category (mpcat40 id, clamped)
  torch::Tensor previous_action;  // [B] int64: previous action + 1, 0 at an episode start
  torch::Tensor episode_start;    // [B] float: 1 where the recurrent state must be reset first
  torch::Tensor features;         // [B, F] float: per-step vector features (GoalReacher: goal-mask statistics)

  PolicyInput index(const torch::Tensor& rows) const;  // a subset of environments
  PolicyInput to(const torch::Device& device) const;
};

struct PolicyOutput {
  torch::Tensor logits;  // [B, A]
  torch::Tensor value;   // [B]
  torch::Tensor state;   // [B, S]: the state after this step
};

class RecurrentPolicy : public torch::nn::Module {
 public:
  virtual std::string model_name() const = 0;
  virtual int num_actions() const = 0;
  virtual torch::Tensor initial_state(int batch, const torch::Device& device) const = 0;
  // The sensors make_input() reads (sensors.h names).
  virtual std::vector<std::string> sensors() const = 0;
  // The ground-truth sensors among them (LearnedAgent::privileged): the policy's privileged inputs.
  virtual std::vector<std::string> privileged_sensors() const { return {}; }
  // Tensors for the current observations of a vectorised environment (on `device`).
  virtual PolicyInput make_input(const sim::env::ObservationBatch& obs, const torch::Device& device) const = 0;
  // One step: resets the state where input.episode_start is set, then steps it.
  virtual PolicyOutput act(const PolicyInput& input, const torch::Tensor& state) = 0;
  // T steps of B sequences (inputs stacked time-major, [T*B, ...]) from `state` [B, S]:
  // logits [T*B, A] and values [T*B]. The default loops act(); encoders batch the frames.
  virtual std::pair<torch::Tensor, torch::Tensor> act_sequence(const PolicyInput& steps, const torch::Tensor& state,
                                                               int T);
};

// A GRU cell unrolled over T steps of B sequences: x [T*B, F] time-major, starts [T*B] (1 resets
// the state before that step), from `state` [B, H]; the states after each step, [T*B, H].
torch::Tensor unroll_gru(torch::nn::GRUCell& gru, const torch::Tensor& x, const torch::Tensor& starts,
                         const torch::Tensor& state, int T);

// The numeric action of a policy index (policies with 4 actions have no look up/down).
inline sim::nav::Action to_action(int index) { return static_cast<sim::nav::Action>(index); }

// The actions of rows of logits [N, A]: each row's most likely, or (sample) one drawn from its
// softmax with `generator` (a CPU generator; the logits may be on any device). With a
// stop_confidence above 0, a row stops only when stop's probability is at least that; a stop
// picked below it becomes the row's most likely (sample: a drawn) other action. A confidence of
// 1 turns the learned stop off: a saturated softmax reads exactly 1 in float, so "at least 1"
// alone would still let a very sure policy stop.
std::vector<sim::nav::Action> pick_actions(const torch::Tensor& logits, bool sample, torch::Generator& generator,
                                           float stop_confidence = 0.f);
// Throws segnav::Error, naming `what`, unless stop_confidence is a probability in [0, 1].
void check_stop_confidence(float stop_confidence, const std::string& what = "stop confidence");

}  // namespace segnav::models::policy
