// SegDT's configuration: the segmenting decision transformer (a causal GPT over per-step tokens,
// Mask2Former's decoder reading its query tokens, actor and critic heads on the last token of
// each observation) sized for a 2-core CPU, its offline loss (SegDT Eq. 1-2) and its training
// schedule. Plain data with every default here; JSON in and out, an unknown key or a wrong type is
// an error naming the field. Torch-free.
#pragma once

#include <cstdint>
#include <nlohmann/json.hpp>
#include <string>

#include "models/seg/segmenter_config.h"

namespace segnav::models::segdt {

struct SegDTModelConfig {
  // The GPT. The paper uses d 768 (GPT-2's); the layer count, heads and positional scheme are not
  // given, so they follow Decision Transformer (GPT-2 pre-norm blocks, learned timestep embedding
  // per step added to every token of that step) plus a learned embedding per token slot. These
  // defaults are sized for 2 cores; models/configs/segdt_paper.json has d 768 with GPT-2 small's
  // 12 layers and 12 heads, the GPT-2 default Decision Transformer builds on.
  int d_model = 128;
  int layers = 3;
  int heads = 4;
  int ffn_dim = 512;
  // Steps the transformer sees; older steps leave the cache. 64 covers a whole ObjectGoal episode
  // (task.max_steps), as the paper trains on up to 64 frames (SegDT §5.1), so a cached episode
  // step is exactly the forward the model was trained on; a shorter context slides, and past it a
  // cached step differs from the uncached forward over the last context_steps steps.
  int context_steps = 64;
  int max_timestep = 128;   // vocabulary of the timestep embedding (episode steps, clamped)
  // Tokens per step: previous action, the image tokens, depth, goal category, `queries`
  // segmentation query tokens, then the goal-mask token, the last token of the observation, which
  // the actor and critic read. The image tokens are every cell of the coarsest pixel-decoder map
  // (image_grid 0: H*W/32^2 at the paper's 160 px, SegDT §4.1) or that map average-pooled to
  // image_grid x image_grid.
  int image_grid = 0;
  // The paper: 50 learnable queries. With query_path "decoder_input" they are the masked decoder's
  // input queries (Mask2Former), so their count is the segmenter decoder's.
  int queries = 16;
  // "decoder_input": the query tokens' outputs, projected to the decoder's width, are its input
  // queries. "offset": the decoder keeps its learned queries and adds a zero-initialised mix of
  // the projected outputs (SegDT starts as the single-frame segmenter).
  std::string query_path = "decoder_input";
  // The goal-mask token also reads hand-made statistics of the mask (area, centroid, mean and min
  // depth), as the GoalReacher RNN does; the paper's mask token is the encoder's alone.
  bool mask_statistics = false;
  int depth_channels = 16;  // the depth and mask encoders' first-stage width (4 residual stages)
  int mask_channels = 16;
  int head_hidden = 128;    // actor and critic MLPs
  int num_actions = 4;      // the teacher's; look up/down are left out when it has 4
  float max_depth = 10.f;   // depth normalisation (the task camera's far plane)
  // The single-frame segmenter whose backbone, pixel decoder and decoder SegDT reuses (filled from
  // its checkpoint at the start of training).
  seg::SegmenterModelConfig segmenter;

  // The side of the image-token grid: image_grid, or the coarsest map's (the backbone's last stage).
  int image_side() const;
  int image_tokens() const { return image_side() * image_side(); }
  int slots_per_step() const { return 1 + image_tokens() + 2 + queries + 1; }
  int query_slot() const { return 1 + image_tokens() + 2; }
  void validate() const;
};

struct SegDTLossConfig {
  // SegDT Eq. 1: lambda_segm = 1, lambda_act = 1, lambda_MSE = 0.1; Eq. 2 (in seg): BCE 5, Dice 5, CE 2.
  float segmentation_weight = 1.f;
  float action_weight = 1.f;
  float value_weight = 0.1f;
  seg::SegmenterLossConfig seg;
  int seg_frames = 32;  // frames per batch that get the segmentation loss (random, valid ones)
};

struct SegDTTrainConfig {
  std::string dataset = "data/trajectories/goalreacher";  // `segnav dataset trajectories` output
  std::string val_dataset;         // optional: action accuracy and goal mIoU every eval_every steps
  std::string segmenter = "models/checkpoints/segmenter.pt";  // initialisation of the segmentation modules
  // SegDT §5.1: AdamW lr 3e-4, betas (0.9, 0.98), weight decay 0.01, linear decay, batch 8.
  int batch = 8;
  long long steps = 3000;
  float lr = 3e-4f;
  float beta1 = 0.9f, beta2 = 0.98f;
  float weight_decay = 0.01f;
  float lr_end_fraction = 0.f;
  int warmup_steps = 100;
  // The decoder starts from the trained segmenter; a smaller rate keeps what it knows while the
  // new modules learn.
  float decoder_lr_scale = 0.1f;
  float max_grad_norm = 1.f;
  // Fraction of the trajectories whose mask token reads the ground-truth goal mask instead of the
  // predicted one, so one checkpoint acts on either (Table 2's GT / SegDT / single-frame rows).
  float ground_truth_mask_fraction = 0.25f;
  // A batch's windows come from trajectories of neighbouring lengths (a random one and the
  // batch - 1 nearest to it in length), so padding to the longest costs little: a window is a
  // whole episode when the context covers it, and attention grows with the square of its length.
  bool group_by_length = true;
  std::uint64_t seed = 0;
  int checkpoint_every = 200;
  int eval_every = 500;
  int eval_episodes = 64;
  int log_every = 10;
};

// The online phase (SegDT §4.2.2, Fig. 3): the GoalReacher RNN acts on ground-truth masks and
// learns by PPO; SegDT learns from the same rollouts by cross-entropy distillation to the RNN's
// action distribution, Eq. 2's segmentation loss, a value regression to the returns and, on the
// steps it drove itself (segdt_acts), a PPO surrogate. It shares the model, loss weights and
// optimiser settings of the offline phase; the rate and schedule are its own.
struct SegDTOnlineConfig {
  std::string init = "models/checkpoints/segdt_offline.pt";   // the offline SegDT it starts from
  std::string teacher = "models/checkpoints/goalreacher.pt";  // the RNN (its task config is the task)
  std::string scenes = "train";
  int envs = 8;             // the paper: 18 agents per worker
  int rollout_steps = 64;   // the paper: up to 64 frames per agent, then 5 PPO epochs
  int scene_rotation = 4;   // updates between swapping in the next scenes of the set
  long long updates = 100;
  int epochs = 2;
  int batch = 8;            // windows of up to context_steps steps per SegDT optimiser step
  // The paper fine-tunes at Adam 1e-5. The RNN keeps that rate; SegDT learns at 3e-5 (decoder at
  // train.decoder_lr_scale). At 1e-4 its goal IoU and val SR fell within 50 updates.
  float lr = 3e-5f;
  float rnn_lr = 1e-5f;
  float ppo_weight = 1.f;   // SegDT's PPO surrogate (its own steps); distillation and value use loss.*
  // SegDT §5.1: gamma 0.99, GAE tau 0.95; clip and entropy as DD-PPO.
  float gamma = 0.99f, tau = 0.95f, clip = 0.2f, entropy_coef = 0.01f;
  // Fraction of the environments (rounded to a count; which ones is drawn per rollout) in which
  // SegDT's sampled action, on its own masks, is executed while the RNN still labels every step.
  // The paper: 0 (the RNN always acts); above 0 SegDT also learns on the states its own actions
  // reach (DAgger's correction).
  float segdt_acts = 0.f;
  std::uint64_t seed = 0;
  int checkpoint_every = 10;
  int log_every = 1;
};

struct SegDTConfig {
  SegDTModelConfig model;
  SegDTLossConfig loss;
  SegDTTrainConfig train;
  SegDTOnlineConfig online;

  void validate() const;
  nlohmann::json to_json() const;
  static SegDTConfig from_json(const nlohmann::json& json);  // throws segnav::Error
  // A checkpoint's config: the complete to_json of its training, so a model key it lacks predates
  // that key and takes the value the file was trained with (query_path "offset", mask_statistics,
  // train.group_by_length false).
  static SegDTConfig from_checkpoint(const nlohmann::json& json);
  static SegDTConfig load(const std::string& path);          // names the file in errors
};

}  // namespace segnav::models::segdt
