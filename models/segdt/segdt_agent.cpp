#include "models/segdt/segdt_agent.h"

#include <torch/torch.h>

#include "models/core/torch_runtime.h"
#include "models/rl/checkpoint.h"
#include "models/seg/predicted_mask_agent.h"
#include "models/segdt/segdt.h"
#include "models/segdt/segdt_trainer.h"
#include "sims/core/check.h"

namespace segnav::models::segdt {

struct SegDTAgent::State {
  SegDTNet net{nullptr};
  torch::Device device = torch::kCPU;
  std::string goal_masks;
  bool sample = false;
  torch::Generator generator;
  nlohmann::json metrics;
  std::vector<KVCache> caches;
  std::vector<std::uint8_t> prediction;
  std::vector<double> last_iou;
  std::vector<float> probs;
  double iou_sum = 0;
  long long iou_frames = 0;
  seg::EpisodeIou episodes;
};

namespace {

std::shared_ptr<SegDTNetImpl> load_net(const std::string& checkpoint, const std::string& device) {
  const auto meta = rl::read_checkpoint_meta(checkpoint, kSegDTModel);
  auto net = std::make_shared<SegDTNetImpl>(SegDTConfig::from_json(meta.config).model);
  rl::load_checkpoint(checkpoint, kSegDTModel, *net, nullptr);
  net->to(parse_device(device));
  net->eval();
  return net;
}

}  // namespace

SegDTAgent::SegDTAgent(const std::string& checkpoint, const std::string& device, const std::string& goal_masks,
                       bool sample, std::uint64_t seed)
    : SegDTAgent(load_net(checkpoint, device), device, goal_masks, sample, seed) {
  state_->metrics = rl::read_checkpoint_meta(checkpoint, kSegDTModel).metrics;
}

SegDTAgent::SegDTAgent(std::shared_ptr<SegDTNetImpl> net, const std::string& device, const std::string& goal_masks,
                       bool sample, std::uint64_t seed)
    : state_(std::make_unique<State>()) {
  SEGNAV_CHECK(goal_masks == "predicted" || goal_masks == "ground_truth",
               "--goal-masks: predicted or ground_truth, not '" + goal_masks + "'");
  auto& s = *state_;
  s.net = SegDTNet(std::move(net));
  s.device = parse_device(device);
  s.goal_masks = goal_masks;
  s.sample = sample;
  s.generator = at::detail::createCPUGenerator(seed);
}

SegDTAgent::~SegDTAgent() = default;
std::string SegDTAgent::name() const { return "segdt+" + state_->goal_masks + "_masks"; }
const std::string& SegDTAgent::goal_masks() const { return state_->goal_masks; }
double SegDTAgent::mean_goal_iou() const { return state_->iou_frames > 0 ? state_->iou_sum / state_->iou_frames : 0.0; }
long long SegDTAgent::iou_frames() const { return state_->iou_frames; }
const std::vector<std::uint8_t>& SegDTAgent::last_prediction() const { return state_->prediction; }
const std::vector<double>& SegDTAgent::last_goal_iou() const { return state_->last_iou; }
const std::vector<float>& SegDTAgent::last_probs() const { return state_->probs; }
const nlohmann::json& SegDTAgent::training_metrics() const { return state_->metrics; }
const seg::EpisodeIou& SegDTAgent::episode_iou() const { return state_->episodes; }

std::vector<sim::nav::Action> SegDTAgent::act(sim::env::VectorEnv& envs, const sim::env::ObservationBatch& obs) {
  torch::NoGradGuard no_grad;
  auto& s = *state_;
  const int N = obs.envs, H = obs.height, W = obs.width, R = s.net->config().segmenter.resolution;
  const std::size_t px = static_cast<std::size_t>(H) * W;
  SEGNAV_CHECK(obs.rgb.size() == px * 3 * static_cast<std::size_t>(N), "SegDT needs RGB observations: the task must render rgb");
  const bool truth = s.goal_masks == "ground_truth";
  s.caches.resize(static_cast<std::size_t>(N));
  auto images = seg::normalise_rgb(torch::from_blob(const_cast<std::uint8_t*>(obs.rgb.data()), {N, H, W, 3}, torch::kUInt8).to(s.device));
  auto depth = torch::from_blob(const_cast<float*>(obs.depth.data()), {N, 1, H, W}, torch::kFloat).to(s.device);
  auto gt = torch::from_blob(const_cast<std::uint8_t*>(obs.goal_mask.data()), {N, 1, H, W}, torch::kUInt8).to(torch::kFloat).to(s.device);
  // Other camera sizes are resized to the model's (as the segmenter does) and the masks back.
  namespace F = torch::nn::functional;
  const bool resized = H != R || W != R;
  if (resized) {
    const std::vector<int64_t> size{R, R};
    images = F::interpolate(images, F::InterpolateFuncOptions().size(size).mode(torch::kBilinear).align_corners(false));
    depth = F::interpolate(depth, F::InterpolateFuncOptions().size(size).mode(torch::kNearest));
    gt = F::interpolate(gt, F::InterpolateFuncOptions().size(size).mode(torch::kNearest));
  }
  gt = gt.squeeze(1);
  const auto pixels = s.net->frame_features(images);
  s.prediction.assign(truth ? 0 : px * static_cast<std::size_t>(N), 0);
  s.last_iou.assign(static_cast<std::size_t>(N), -1.0);
  const int A = s.net->config().num_actions;
  s.probs.assign(static_cast<std::size_t>(N * A), 0.f);
  std::vector<sim::nav::Action> actions(static_cast<std::size_t>(N), sim::nav::Action::kStop);
  const auto opts = torch::TensorOptions().dtype(torch::kLong).device(s.device);
  for (int e = 0; e < N; ++e) {
    const auto k = static_cast<std::size_t>(e);
    auto& env = envs.env(e);
    if (env.idle()) continue;
    auto& cache = s.caches[k];
    if (obs.previous_action[k] < 0) cache.clear();
    seg::PixelDecoderOutput one{pixels.mask_features.slice(0, e, e + 1), {}};
    for (const auto& m : pixels.multi_scale) one.multi_scale.push_back(m.slice(0, e, e + 1));
    FrameInputs in{images.slice(0, e, e + 1), depth.slice(0, e, e + 1),
                   torch::full({1}, static_cast<int64_t>(obs.goal_category[k]), opts),
                   torch::full({1}, static_cast<int64_t>(obs.previous_action[k] + 1), opts),
                   torch::full({1}, static_cast<int64_t>(env.steps()), opts)};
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
      const auto predicted_mask = seg::category_mask(s.prediction.data() + k * px, px, obs.goal_category[k]);
      const double iou = seg::mask_iou(predicted_mask.data(), obs.goal_mask.data() + k * px, px);
      s.last_iou[k] = iou;
      s.episodes.add(env.episode().scene_id, env.episode().episode_id, predicted_mask.data(), obs.goal_mask.data() + k * px, px);
      if (iou >= 0) {
        s.iou_sum += iou;
        ++s.iou_frames;
      }
    }
    const auto probs = torch::softmax(out.logits, 0).to(torch::kCPU).contiguous();
    std::copy(probs.data_ptr<float>(), probs.data_ptr<float>() + A, s.probs.begin() + static_cast<std::ptrdiff_t>(k * A));
    const auto pick = s.sample ? torch::multinomial(probs, 1, false, s.generator)[0].item<int64_t>()
                               : probs.argmax().item<int64_t>();
    actions[k] = static_cast<sim::nav::Action>(pick);
  }
  return actions;
}

}  // namespace segnav::models::segdt
