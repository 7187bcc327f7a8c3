#include "models/segdt/segdt_agent.h"

#include <torch/torch.h>

#include <map>
#include <utility>

#include "models/core/checkpoint.h"
#include "models/core/sensor_tensor.h"
#include "models/core/torch_runtime.h"
#include "models/policy/goalreacher.h"
#include "models/policy/policy.h"
#include "models/seg/predicted_mask_agent.h"
#include "models/segdt/segdt.h"
#include "models/segdt/segdt_trainer.h"
#include "sims/core/check.h"

namespace segnav::models::segdt {

// The network as a learned agent: it reads RGB, depth, the goal category and the previous action
// (and, with ground-truth masks, the goal mask), nothing else.
class SegDTPolicy : public sim::env::LearnedAgent {
 public:
  SegDTNet net{nullptr};
  torch::Device device = torch::kCPU;
  std::string goal_masks;
  bool sample = false;
  float stop_confidence = 0.f;
  torch::Generator generator;
  std::vector<KVCache> caches;
  std::vector<int> steps;                 // per environment: steps into its episode
  std::vector<std::uint8_t> prediction;   // the last step's category maps
  std::vector<float> probs;

  std::string name() const override { return "segdt+" + goal_masks + "_masks"; }
  std::vector<std::string> sensors() const override {
    std::vector<std::string> names{"rgb", "depth", "goal_category", "previous_action"};
    if (goal_masks == "ground_truth") names.push_back("goal_mask");
    return names;
  }
  std::vector<std::string> privileged() const override {
    return goal_masks == "ground_truth" ? std::vector<std::string>{"goal_mask"} : std::vector<std::string>{};
  }
  std::vector<sim::nav::Action> act(const sim::env::ObservationBatch& obs) override;
};

struct SegDTAgent::State {
  SegDTPolicy policy;
  nlohmann::json metrics;
  seg::GoalMaskScore score;
  std::map<std::pair<std::string, std::string>, nlohmann::json> stops;  // by scene id, episode id
};

namespace {

std::shared_ptr<SegDTNetImpl> load_net(const std::string& checkpoint, const std::string& device) {
  const auto meta = read_checkpoint_meta(checkpoint, kSegDTModel);
  auto net = std::make_shared<SegDTNetImpl>(SegDTConfig::from_checkpoint(meta.config).model);
  load_checkpoint(checkpoint, kSegDTModel, *net, nullptr);
  net->to(parse_device(device));
  net->eval();
  return net;
}

}  // namespace

SegDTAgent::SegDTAgent(const std::string& checkpoint, const std::string& device, const std::string& goal_masks,
                       bool sample, std::uint64_t seed, float stop_confidence)
    : SegDTAgent(load_net(checkpoint, device), device, goal_masks, sample, seed, stop_confidence) {
  state_->metrics = read_checkpoint_meta(checkpoint, kSegDTModel).metrics;
}

SegDTAgent::SegDTAgent(std::shared_ptr<SegDTNetImpl> net, const std::string& device, const std::string& goal_masks,
                       bool sample, std::uint64_t seed, float stop_confidence)
    : state_(std::make_unique<State>()) {
  SEGNAV_CHECK(goal_masks == "predicted" || goal_masks == "ground_truth",
               "--goal-masks: predicted or ground_truth, not '" + goal_masks + "'");
  auto& s = state_->policy;
  s.net = SegDTNet(std::move(net));
  s.device = parse_device(device);
  s.goal_masks = goal_masks;
  s.sample = sample;
  policy::check_stop_confidence(stop_confidence);
  s.stop_confidence = stop_confidence;
  s.generator = at::detail::createCPUGenerator(seed);
}

SegDTAgent::~SegDTAgent() = default;
std::string SegDTAgent::name() const { return state_->policy.name(); }
std::vector<std::string> SegDTAgent::sensors() const {
  auto names = state_->policy.sensors();
  if (state_->policy.goal_masks == "predicted") names.push_back("goal_mask");  // scored against the truth
  return names;
}
const std::string& SegDTAgent::goal_masks() const { return state_->policy.goal_masks; }
double SegDTAgent::mean_goal_iou() const { return state_->score.mean_goal_iou(); }
long long SegDTAgent::iou_frames() const { return state_->score.iou_frames(); }
const std::vector<std::uint8_t>& SegDTAgent::last_prediction() const { return state_->policy.prediction; }
const std::vector<double>& SegDTAgent::last_goal_iou() const { return state_->score.last_goal_iou(); }
const std::vector<float>& SegDTAgent::last_probs() const { return state_->policy.probs; }
const nlohmann::json& SegDTAgent::training_metrics() const { return state_->metrics; }
const seg::EpisodeIou& SegDTAgent::episode_iou() const { return state_->score.episode_iou(); }

namespace {

// The mask token's statistics (policy::goal_mask_statistics) of one H x W binary mask over its
// depth: area fraction, mean and minimum depth, the depths null for an empty mask.
nlohmann::json mask_statistics(const std::uint8_t* mask, const float* depth, int H, int W, float max_depth) {
  const auto m = torch::from_blob(const_cast<std::uint8_t*>(mask), {1, H, W}, torch::kUInt8).to(torch::kFloat);
  const auto d = torch::from_blob(const_cast<float*>(depth), {1, H, W}, torch::kFloat);
  const auto s = policy::goal_mask_statistics(m, d, max_depth)[0];  // area, cx, cy, mean depth, min depth
  const double area = s[0].item<double>();
  return {{"area", area},
          {"mean_depth", area > 0 ? nlohmann::json(s[3].item<double>()) : nlohmann::json()},
          {"min_depth", area > 0 ? nlohmann::json(s[4].item<double>()) : nlohmann::json()}};
}

}  // namespace

std::vector<sim::nav::Action> SegDTAgent::drive(sim::env::SimulatorAccess& sim) {
  auto& s = *state_;
  auto actions = s.policy.drive(sim);
  const bool predicted = s.policy.goal_masks == "predicted";
  if (predicted) s.score.add(sim, s.policy.prediction);
  const auto& obs = sim.observations();
  const int H = obs.height, W = obs.width;
  const std::size_t pixels = static_cast<std::size_t>(H) * W;
  const auto& config = s.policy.net->config();
  const auto A = static_cast<std::size_t>(config.num_actions);
  for (int e = 0; e < obs.envs; ++e) {
    const auto k = static_cast<std::size_t>(e);
    if (sim.env(e).idle() || actions[k] != sim::nav::Action::kStop) continue;
    nlohmann::json record = {{"step", s.policy.steps[k]}, {"stop_probability", s.policy.probs[k * A]}};
    if (predicted) {
      const auto depth = obs.get<float>("depth").data() + k * pixels;
      const auto mask = seg::category_mask(s.policy.prediction.data() + k * pixels, pixels,
                                           obs.get<std::int32_t>("goal_category")[k]);
      record["iou"] = s.score.last_goal_iou()[k];
      record["predicted"] = mask_statistics(mask.data(), depth, H, W, config.max_depth);
      record["ground_truth"] =
          mask_statistics(obs.get<std::uint8_t>("goal_mask").data() + k * pixels, depth, H, W, config.max_depth);
    }
    const auto& episode = sim.env(e).episode();
    s.stops[{episode.scene_id, episode.episode_id}] = std::move(record);
  }
  return actions;
}

nlohmann::json SegDTAgent::stop_record(const std::string& scene_id, const std::string& episode_id) const {
  const auto it = state_->stops.find({scene_id, episode_id});
  return it == state_->stops.end() ? nlohmann::json() : it->second;
}

std::vector<sim::nav::Action> SegDTPolicy::act(const sim::env::ObservationBatch& obs) {
  torch::NoGradGuard no_grad;
  auto& s = *this;
  const int N = obs.envs, H = obs.height, W = obs.width, R = s.net->config().segmenter.resolution;
  const std::size_t px = static_cast<std::size_t>(H) * W;
  const bool truth = s.goal_masks == "ground_truth";
  s.caches.resize(static_cast<std::size_t>(N));
  s.steps.resize(static_cast<std::size_t>(N), 0);
  auto images = seg::normalise_rgb(sensor_tensor(obs, "rgb").to(s.device));
  auto depth = sensor_tensor(obs, "depth").view({N, 1, H, W}).to(s.device);
  auto gt = truth ? sensor_tensor(obs, "goal_mask").view({N, 1, H, W}).to(torch::kFloat).to(s.device) : torch::Tensor();
  const auto goal_category = obs.get<std::int32_t>("goal_category");
  const auto previous_action = obs.get<std::int32_t>("previous_action");
  // Other camera sizes are resized to the model's (as the segmenter does) and the masks back.
  namespace F = torch::nn::functional;
  const bool resized = H != R || W != R;
  if (resized) {
    const std::vector<int64_t> size{R, R};
    images = F::interpolate(images, F::InterpolateFuncOptions().size(size).mode(torch::kBilinear).align_corners(false));
    depth = F::interpolate(depth, F::InterpolateFuncOptions().size(size).mode(torch::kNearest));
    if (truth) gt = F::interpolate(gt, F::InterpolateFuncOptions().size(size).mode(torch::kNearest));
  }
  if (truth) gt = gt.squeeze(1);
  const auto pixels = s.net->frame_features(images);
  s.prediction.assign(truth ? 0 : px * static_cast<std::size_t>(N), 0);
  const int A = s.net->config().num_actions;
  s.probs.assign(static_cast<std::size_t>(N * A), 0.f);
  std::vector<sim::nav::Action> actions(static_cast<std::size_t>(N), sim::nav::Action::kStop);
  const auto opts = torch::TensorOptions().dtype(torch::kLong).device(s.device);
  for (int e = 0; e < N; ++e) {
    const auto k = static_cast<std::size_t>(e);
    if (!obs.active[k]) continue;
    auto& cache = s.caches[k];
    if (obs.episode_start[k]) {
      cache.clear();
      s.steps[k] = 0;
    }
    seg::PixelDecoderOutput one{pixels.mask_features.slice(0, e, e + 1), {}};
    for (const auto& m : pixels.multi_scale) one.multi_scale.push_back(m.slice(0, e, e + 1));
    FrameInputs in{images.slice(0, e, e + 1), depth.slice(0, e, e + 1),
                   torch::full({1}, static_cast<int64_t>(goal_category[k]), opts),
                   torch::full({1}, static_cast<int64_t>(previous_action[k] + 1), opts),
                   torch::full({1}, static_cast<int64_t>(s.steps[k]++), opts)};
    const auto out = s.net->step(one, in, cache, truth ? gt.slice(0, e, e + 1) : torch::Tensor());
    if (!truth) {
      auto map = out.semantic;
      if (resized)
        map = F::interpolate(map.view({1, 1, R, R}).to(torch::kFloat),
                             F::InterpolateFuncOptions().size(std::vector<int64_t>{H, W}).mode(torch::kNearest))
                  .to(torch::kUInt8)
                  .view({H, W});
      map = map.to(torch::kCPU).contiguous();
      std::copy(map.data_ptr<std::uint8_t>(), map.data_ptr<std::uint8_t>() + px, s.prediction.begin() + static_cast<std::ptrdiff_t>(k * px));
    }
    const auto probs = torch::softmax(out.logits, 0).to(torch::kCPU).contiguous();
    std::copy(probs.data_ptr<float>(), probs.data_ptr<float>() + A, s.probs.begin() + static_cast<std::ptrdiff_t>(k * A));
    actions[k] = policy::pick_actions(out.logits.unsqueeze(0), s.sample, s.generator, s.stop_confidence).front();
  }
  return actions;
}

}  // namespace segnav::models::segdt
