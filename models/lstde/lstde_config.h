// The L-sTDE configuration: the navigation model's sizes, the counterfactual setting it is trained
// for, the layout prior alpha* and the training schedule (DAgger from the shortest-path follower,
// then PPO, as GoalReacher's), as plain data with every default here. JSON in and out; an unknown
// key or a wrong type is an error naming the field. Torch-free.
#pragma once

#include <nlohmann/json.hpp>
#include <string>

#include "models/lstde/layout_estimator.h"
#include "models/policy/goalreacher_config.h"
#include "sims/task/task_config.h"

namespace segnav::models::lstde {

// The counterfactual settings of the L-sTDE paper's Table 1: I, the fact model alone (a-bar by
// assigning s-bar, g-bar to it); II, a separately trained counterfactual model pi-bar (trained
// with S and G always masked); III, one model with S and G randomly masked in training.
enum class Setting { kI, kII, kIII };
const char* setting_name(Setting s);
Setting setting_from_name(const std::string& name);  // "I" | "II" | "III"; throws segnav::Error

struct LstdeModelConfig {
  int resolution = 32;         // depth encoder input side (observations are area-downsampled)
  int base_channels = 16;      // ResNet stages c, 2c, 4c
  int compress_channels = 16;
  int visual_dim = 128;
  int object_dim = 128;        // the object-relation features' embedding
  int hidden_size = 256;       // GRU
  int category_embedding = 32;
  int action_embedding = 16;
  int num_actions = 4;         // stop, forward, turn left, turn right (the follower never looks up/down)
  float max_depth = 10.f;      // the task camera's far plane
  bool layout_gating = true;   // z <- z * (w x g): the goal row of the layout expectation gates S
  // w's goal row also enters the GRU on its own (embedded as wide as the goal category). It is the
  // experience Z that a-bar = pi(A | do(S = s-bar, G = g-bar), Z = Z_{s,g}) keeps factual (the
  // L-sTDE paper, Alg. 3 line 9): where w only gates S, do(S = 0) leaves a-bar no layout at all.
  // Off in the files trained before it.
  bool layout_input = false;
  // The split of the L-sTDE paper's S, G and Z (Alg. 3, lines 7 and 9) into inputs of their own:
  // S, the object-relation features as observed, enters on a direct path; G, the goal category
  // and the goal's own row of S; Z, the experience, is z ⊙ [w × g] (S gated by w's goal row),
  // computed once from the fact's s, g and w and embedded on its own path. a-bar = pi(A |
  // do(S = s-bar, G = g-bar), Z = Z_{s,g}) replaces S and G and keeps the fact's Z tensor. Off
  // (the files trained before it): S reaches the policy only through the gate, so do(S = 0)
  // zeroes Z too.
  bool experience_path = false;
  // w's goal row over object categories only: the structural ones (kStructuralCategories: wall,
  // floor, ceiling and the rest present in nearly every view) gate nothing and the row is
  // renormalised over the others. Off in the files trained before it.
  bool layout_objects_only = false;
  int max_instances = 3;       // detection counts are clipped here before scaling to [0, 1]

  void validate() const;
};

struct LstdeConfig {
  LstdeModelConfig model;
  Setting setting = Setting::kIII;
  // Setting III: the fraction of training episodes run with S and G masked (do(S = 0, G = 0)),
  // "motivated by the dropout operation"; the paper gives no rate. Settings I and II ignore it
  // (0 and 1).
  float mask_probability = 0.5f;
  // The fraction of training episodes run with w's goal row uniform (do(Z = z-bar): the layout
  // removed, S and G factual), drawn apart from the S and G masking. It lets the network learn the
  // layout-free policy a_z-bar that sTDE's layout form moves towards where the layout gap is large;
  // not in the paper. 0 in the files trained before it.
  float layout_mask_probability = 0.f;
  // alpha*: per-observation co-detections (`segnav scene stats --per-observation` JSON). Empty:
  // counted over prior_scenes at the start of training. The counts travel in the checkpoint.
  std::string prior;
  std::string prior_scenes = "train:50";
  int prior_frames = 40;       // per scene
  double prior_smoothing = 1.0;  // added to every count (a Dirichlet needs positive parameters)
  // Each row of counts scaled to this total before smoothing (0: raw counts). Raw counts over
  // 2,000 views make a row sum ~3,000, so that one view barely moves it (a bed seen with a counter,
  // appliances and a sink: KL 0.2); at 200 the same view gives 0.8 and a typical bedroom view 0.1,
  // so that the gap summed over the categories in view meets the paper's epsilon = 2 on atypical
  // views and stays below it on typical ones (computed from the training prior, not tuned on val).
  double prior_strength = 200.0;
  // train.teacher "layout_explorer": a category is a cue for a goal when views of the goal show
  // it this many times as often as views overall (layout_cues). 2 keeps the furniture of the
  // goal's room (a chest of drawers for a bed; towel, shower, bathtub, mirror, sink for a toilet)
  // and drops what every room has (walls, doors, windows); chosen from the training prior.
  double teacher_cue_min_lift = 2.0;
  // The cue table of the layout-guided teacher (from prior_counts).
  std::vector<std::vector<float>> teacher_cues() const;
  LayoutPrior layout_prior() const;  // from prior_counts; throws segnav::Error when it is missing
  nlohmann::json prior_counts;   // filled at training start: the co-detection JSON used
  policy::TrainScheduleConfig train;
  sim::task::TaskConfig task = default_task();

  static sim::task::TaskConfig default_task();  // ObjectNav, no RGB (depth and semantics only)
  // The masking rate the setting trains with.
  float training_mask_probability() const;
  void validate() const;
  nlohmann::json to_json() const;
  static LstdeConfig from_json(const nlohmann::json& json);  // throws segnav::Error
  static LstdeConfig load(const std::string& path);          // names the file in errors
};

}  // namespace segnav::models::lstde
