#include "models/lstde/lstde_net.h"

#include <cmath>

#include "models/core/conv_blocks.h"
#include "models/core/sensor_tensor.h"
#include "sims/core/check.h"
#include "sims/scene/categories.h"

namespace segnav::models::lstde {
namespace {

constexpr int kCategoryVocabulary = 64;  // goal category ids (mpcat40), 0 = none (masked or unknown)

bool is_structural(int category) {
  for (auto c : kStructuralCategories)
    if (c == category) return true;
  return false;
}

}  // namespace

const char* intervention_name(Intervention i) { return i == Intervention::kZero ? "zero" : "random"; }

Intervention intervention_from_name(const std::string& name) {
  if (name == "zero") return Intervention::kZero;
  if (name == "random") return Intervention::kRandom;
  throw Error("unknown intervention '" + name + "': use zero or random");
}

torch::Tensor object_relation_features(const torch::Tensor& semantic, const torch::Tensor& depth_m,
                                       const torch::Tensor& detections, int categories, float max_depth,
                                       int max_instances) {
  const auto N = semantic.size(0), H = semantic.size(1), W = semantic.size(2);
  auto ids = semantic.to(torch::kLong).clamp(0, categories - 1);
  auto masks = torch::one_hot(ids, categories).to(torch::kFloat).permute({0, 3, 1, 2});  // [N, K, H, W]
  auto pixels = masks.sum({2, 3});
  auto denom = pixels.clamp_min(1.f);
  auto xs = torch::linspace(-1, 1, W, masks.options()).view({1, 1, 1, W});
  auto bearing = (masks * xs).sum({2, 3}) / denom;
  auto depth = depth_m.view({N, 1, H, W});
  auto distance = torch::where(pixels.gt(0), (masks * depth).sum({2, 3}) / denom / max_depth,
                               torch::ones_like(pixels)).clamp(0, 1);
  auto count = detections.to(torch::kFloat).clamp(0, max_instances) / static_cast<float>(max_instances);
  return torch::stack({count, pixels / static_cast<float>(H * W), bearing, distance}, 2);
}

LstdeObservationEncoder::LstdeObservationEncoder(LstdeModelConfig model, LayoutPrior prior)
    : model_(std::move(model)), prior_(std::move(prior)) {
  SEGNAV_CHECK(prior_.categories == sim::kCategoryCount,
               "L-sTDE: the layout prior has " + std::to_string(prior_.categories) + " categories, the simulator " +
                   std::to_string(sim::kCategoryCount));
  for (int c = 0; c < prior_.categories; ++c) object_count_ += !model_.layout_objects_only || !is_structural(c);
}

std::vector<std::string> LstdeObservationEncoder::sensors() {
  return {"depth", "semantic", "detections", "goal_category", "gps_compass", "previous_action"};
}

void LstdeObservationEncoder::set_episode_masking(float p, std::uint64_t seed) {
  mask_probability_ = p;
  mask_rng_.seed(seed);
}

void LstdeObservationEncoder::set_layout_masking(float p, std::uint64_t seed) {
  layout_mask_probability_ = p;
  layout_mask_rng_.seed(seed);
}

LstdeObservationEncoder::Step LstdeObservationEncoder::encode(const sim::env::ObservationBatch& obs,
                                                              const torch::Device& device) {
  const long N = obs.envs, H = obs.height, W = obs.width;
  const int K = prior_.categories;
  const FeatureLayout at{K};
  if (static_cast<long>(estimators_.size()) != N) {
    estimators_.assign(static_cast<std::size_t>(N), LayoutEstimator(prior_));
    masked_.assign(static_cast<std::size_t>(N), 0);
    layout_masked_.assign(static_cast<std::size_t>(N), 0);
  }
  auto depth_m = sensor_tensor(obs, "depth").view({N, H, W});
  auto semantic = sensor_tensor(obs, "semantic").view({N, H, W});
  auto detections = sensor_tensor(obs, "detections").view({N, K});
  auto objects = object_relation_features(semantic, depth_m, detections, K, model_.max_depth, model_.max_instances);
  auto features = torch::zeros({N, at.size()});
  features.slice(1, 0, at.goal_row()).copy_(objects.view({N, K * kObjectFeatures}));
  auto category = sensor_tensor(obs, "goal_category").view({N}).to(torch::kLong);
  auto prev = sensor_tensor(obs, "previous_action").view({N}).to(torch::kLong);
  const auto goals = obs.get<std::int32_t>("goal_category");
  const auto previous = obs.get<std::int32_t>("previous_action");
  const auto gps = obs.get<float>("gps_compass");
  const auto counts = obs.get<std::int32_t>("detections");
  std::uniform_real_distribution<float> coin(0, 1);
  Step step;
  step.gap.resize(static_cast<std::size_t>(N));
  step.goal_row.resize(static_cast<std::size_t>(N));
  auto f = features.accessor<float, 2>();
  auto o = objects.accessor<float, 3>();
  for (long i = 0; i < N; ++i) {
    const auto k = static_cast<std::size_t>(i);
    auto& estimator = estimators_[k];
    if (previous[k] < 0) {
      estimator.reset();
      masked_[k] = mask_probability_ > 0 && coin(mask_rng_) < mask_probability_;
      layout_masked_[k] = layout_mask_probability_ > 0 && coin(layout_mask_rng_) < layout_mask_probability_;
    }
    const float* pose = gps.data() + 3 * i;
    const auto update = estimator.observe(LayoutEstimator::pose_key(pose[0], pose[1], pose[2]),
                                          counts.subspan(static_cast<std::size_t>(i * K), static_cast<std::size_t>(K)));
    step.gap[k] = update.gap;
    const long g = goals[k];
    auto& row = step.goal_row[k];
    if (g >= 0 && g < K)
      row.assign(update.expectation.begin() + g * K, update.expectation.begin() + (g + 1) * K);
    else
      row.assign(static_cast<std::size_t>(K), 1.0 / K);
    const auto weights = gate(row);
    if (model_.layout_objects_only)  // the row as it gates: over the object categories
      for (int j = 0; j < K; ++j) row[static_cast<std::size_t>(j)] = weights[static_cast<std::size_t>(j)] / object_count();
    for (int j = 0; j < K; ++j) f[i][at.goal_row() + j] = weights[static_cast<std::size_t>(j)];
    if (g >= 0 && g < K)
      for (int c = 0; c < kObjectFeatures; ++c) f[i][at.goal_objects() + c] = o[i][g][c];
    f[i][at.pose()] = pose[0] / 10.f;
    f[i][at.pose() + 1] = pose[1] / 10.f;
    f[i][at.pose() + 2] = std::sin(pose[2]);
    f[i][at.pose() + 3] = std::cos(pose[2]);
  }
  write_experience(features);
  auto visual = depth_m.view({N, 1, H, W}).div(model_.max_depth).clamp(0, 1);
  if (H != model_.resolution || W != model_.resolution)
    visual = torch::adaptive_avg_pool2d(visual, {model_.resolution, model_.resolution});
  auto start = prev.lt(0).to(torch::kFloat);
  prev = (prev + 1).clamp(0, sim::nav::kActionCount);
  policy::PolicyInput input{visual.contiguous(), category.clamp(0, kCategoryVocabulary - 1), prev, start, features};
  // Masked training episodes see what the zero intervention shows a-bar; layout-masked ones what
  // without_layout shows a_z-bar.
  auto rows_of = [N](const std::vector<char>& flags) {
    std::vector<long> rows;
    for (long i = 0; i < N; ++i)
      if (flags[static_cast<std::size_t>(i)]) rows.push_back(i);
    return torch::tensor(rows, torch::kLong);
  };
  auto rows = rows_of(masked_);
  if (rows.numel() > 0) {
    auto gen = at::detail::createCPUGenerator(0);
    auto replaced = counterfactual(input.index(rows), Intervention::kZero, gen);
    input.features.index_copy_(0, rows, replaced.features);
    input.category.index_copy_(0, rows, replaced.category);
  }
  rows = rows_of(layout_masked_);
  if (rows.numel() > 0) input.features.index_copy_(0, rows, without_layout(input.index(rows)).features);
  step.input = input.to(device);
  return step;
}

policy::PolicyInput LstdeObservationEncoder::counterfactual(const policy::PolicyInput& fact, Intervention how,
                                                            torch::Generator& generator) const {
  const int K = prior_.categories;
  const FeatureLayout at{K};
  auto in = fact;
  in.features = fact.features.clone();
  in.category = fact.category.clone();
  const auto N = in.features.size(0);
  const auto opts = in.features.options();
  auto objects = in.features.slice(1, 0, at.goal_row());
  auto gate = in.features.slice(1, at.goal_row(), at.goal_objects());
  auto goal_objects = in.features.slice(1, at.goal_objects(), at.pose());
  // Z (and the w it was made from) keep the fact's values: only S and G are intervened.
  if (!model_.experience_path && !model_.layout_input)
    gate.copy_(torch::tensor(uniform_gate()).to(opts.device()).expand({N, K}));
  if (how == Intervention::kZero) {
    objects.zero_();
    goal_objects.zero_();
    in.category.zero_();
    return in;
  }
  // Random: about one category in ten present, with values drawn over S's ranges; a random goal.
  auto uniform = [&](std::vector<int64_t> shape) { return at::rand(shape, generator, opts.dtype(torch::kFloat)).to(opts.device()); };
  auto present = uniform({N, K}).lt(0.1f).to(torch::kFloat);
  auto count = (uniform({N, K}) * model_.max_instances).floor().add(1).div(model_.max_instances);
  auto s = torch::stack({present * count, present * uniform({N, K}) * 0.2f, present * (uniform({N, K}) * 2 - 1),
                         torch::where(present.gt(0), uniform({N, K}), torch::ones({N, K}, opts))},
                        2);
  objects.copy_(s.view({N, K * kObjectFeatures}));
  const auto& goals = sim::kGoalCategories;
  auto pick = (uniform({N}) * static_cast<float>(goals.size())).floor().to(torch::kLong).clamp(0, static_cast<long>(goals.size()) - 1);
  auto ids = torch::tensor(std::vector<long>(goals.begin(), goals.end()), torch::kLong).to(opts.device()).index_select(0, pick);
  in.category = ids;
  goal_objects.copy_(s.index({torch::arange(N, torch::TensorOptions().dtype(torch::kLong).device(opts.device())), ids}));
  return in;
}

policy::PolicyInput LstdeObservationEncoder::without_layout(const policy::PolicyInput& fact) const {
  const int K = prior_.categories;
  const FeatureLayout at{K};
  auto in = fact;
  in.features = fact.features.clone();
  const auto N = in.features.size(0);
  in.features.slice(1, at.goal_row(), at.goal_objects())
      .copy_(torch::tensor(uniform_gate()).to(in.features.device()).expand({N, K}));
  write_experience(in.features);
  return in;
}

std::vector<float> LstdeObservationEncoder::gate(const std::vector<double>& goal_row) const {
  const int K = prior_.categories;
  SEGNAV_CHECK(static_cast<int>(goal_row.size()) == K, "L-sTDE: w's goal row has " + std::to_string(goal_row.size()) +
                                                           " entries, the prior " + std::to_string(K));
  std::vector<float> out(static_cast<std::size_t>(K), 0.f);
  double total = 0;
  for (int c = 0; c < K; ++c)
    if (!model_.layout_objects_only || !is_structural(c)) total += goal_row[static_cast<std::size_t>(c)];
  // Without layout_objects_only the row sums to 1 already and scales by K as it always has.
  const double scale = !model_.layout_objects_only ? K : total > 0 ? object_count() / total : 0.0;
  for (int c = 0; c < K; ++c)
    if (!model_.layout_objects_only || !is_structural(c))
      out[static_cast<std::size_t>(c)] = static_cast<float>(goal_row[static_cast<std::size_t>(c)] * scale);
  return out;
}

std::vector<float> LstdeObservationEncoder::uniform_gate() const {
  return gate(std::vector<double>(static_cast<std::size_t>(prior_.categories), 1.0 / prior_.categories));
}

void LstdeObservationEncoder::write_experience(torch::Tensor& features) const {
  const int K = prior_.categories;
  const FeatureLayout at{K};
  const auto N = features.size(0);
  auto objects = features.slice(1, 0, at.goal_row()).view({N, K, kObjectFeatures});
  auto z = model_.layout_gating ? objects * features.slice(1, at.goal_row(), at.goal_objects()).unsqueeze(2) : objects;
  features.slice(1, at.experience(), at.size()).copy_(z.reshape({N, K * kObjectFeatures}));
}

LstdeNetImpl::LstdeNetImpl(const LstdeModelConfig& config, LayoutPrior prior)
    : config_(config), prior_(std::move(prior)) {
  config_.validate();
  encoder_ = std::make_unique<LstdeObservationEncoder>(config_, prior_);
  const int c = config_.base_channels, K = prior_.categories;
  torch::nn::Sequential enc;
  core::add_down_stage(enc, 1, c);
  core::add_down_stage(enc, c, 2 * c);
  core::add_down_stage(enc, 2 * c, 4 * c);
  enc->push_back(torch::nn::Conv2d(torch::nn::Conv2dOptions(4 * c, config_.compress_channels, 1)));
  enc->push_back(torch::nn::Functional(torch::relu));
  enc->push_back(torch::nn::Flatten());
  depth_encoder_ = register_module("depth_encoder", enc);
  const int side = config_.resolution / 8;
  depth_fc_ = register_module("depth_fc", torch::nn::Linear(config_.compress_channels * side * side, config_.visual_dim));
  object_fc_ = register_module("object_fc", torch::nn::Linear(K * kObjectFeatures, config_.object_dim));
  if (config_.experience_path)
    experience_fc_ = register_module("experience_fc", torch::nn::Linear(K * kObjectFeatures, config_.object_dim));
  category_ = register_module("category", torch::nn::Embedding(kCategoryVocabulary, config_.category_embedding));
  action_ = register_module("previous_action", torch::nn::Embedding(sim::nav::kActionCount + 1, config_.action_embedding));
  if (config_.layout_input) layout_fc_ = register_module("layout_fc", torch::nn::Linear(K, config_.category_embedding));
  const int gru_in = config_.visual_dim + config_.object_dim + config_.category_embedding + config_.action_embedding +
                     kObjectFeatures + kPoseFeatures + (config_.layout_input ? config_.category_embedding : 0) +
                     (config_.experience_path ? config_.object_dim : 0);
  gru_ = register_module("gru", torch::nn::GRUCell(gru_in, config_.hidden_size));
  actor_ = register_module("actor", torch::nn::Linear(config_.hidden_size, config_.num_actions));
  critic_ = register_module("critic", torch::nn::Linear(config_.hidden_size, 1));
  torch::NoGradGuard no_grad;
  actor_->weight.mul_(0.01);
  actor_->bias.zero_();
}

torch::Tensor LstdeNetImpl::initial_state(int batch, const torch::Device& device) const {
  return torch::zeros({batch, config_.hidden_size}, torch::TensorOptions().device(device));
}

policy::PolicyInput LstdeNetImpl::make_input(const sim::env::ObservationBatch& obs, const torch::Device& device) const {
  return encoder_->encode(obs, device).input;
}

torch::Tensor LstdeNetImpl::embed(const policy::PolicyInput& input) {
  const int K = prior_.categories;
  const FeatureLayout at{K};
  const auto N = input.features.size(0);
  auto objects = input.features.slice(1, 0, at.goal_row());
  auto layout = input.features.slice(1, at.goal_row(), at.goal_objects());
  // Layout encoding (the L-sTDE paper, Sec. 4.2): z <- z * (w x g), the goal's row of the layout
  // expectation weighting each category's object features. With the experience path that product
  // is Z, an input of its own (the encoder's), and S enters as observed; without it S is gated here.
  if (!config_.experience_path && config_.layout_gating)
    objects = (objects.view({N, K, kObjectFeatures}) * layout.unsqueeze(2)).reshape({N, K * kObjectFeatures});
  std::vector<torch::Tensor> parts{torch::relu(depth_fc_(depth_encoder_->forward(input.visual))),
                                   torch::relu(object_fc_(objects)), category_(input.category),
                                   action_(input.previous_action),
                                   input.features.slice(1, at.goal_objects(), at.experience())};
  if (config_.experience_path) parts.push_back(torch::relu(experience_fc_(input.features.slice(1, at.experience(), at.size()))));
  if (config_.layout_input) parts.push_back(torch::relu(layout_fc_(layout)));
  return torch::cat(parts, 1);
}

policy::PolicyOutput LstdeNetImpl::act(const policy::PolicyInput& input, const torch::Tensor& state) {
  auto h = gru_(embed(input), state * (1 - input.episode_start).unsqueeze(1));
  return {actor_(h), critic_(h).squeeze(1), h};
}

std::pair<torch::Tensor, torch::Tensor> LstdeNetImpl::act_sequence(const policy::PolicyInput& steps,
                                                                   const torch::Tensor& state, int T) {
  auto h = policy::unroll_gru(gru_, embed(steps), steps.episode_start, state, T);
  return {actor_(h), critic_(h).squeeze(1)};
}

}  // namespace segnav::models::lstde
