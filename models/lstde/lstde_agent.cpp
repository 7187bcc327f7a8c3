#include "models/lstde/lstde_agent.h"

#include <cmath>

#include "models/core/checkpoint.h"
#include "models/core/torch_runtime.h"
#include "sims/core/check.h"
#include "sims/env/co_detection.h"

namespace segnav::models::lstde {

const char* navigate_name(Navigate n) {
  switch (n) {
    case Navigate::kFact: return "a";
    case Navigate::kCounterfactual: return "abar";
    case Navigate::kStde: return "stde";
    case Navigate::kLayoutFree: return "a-nolayout";
  }
  return "?";
}

Navigate navigate_from_name(const std::string& name) {
  for (auto n : {Navigate::kFact, Navigate::kCounterfactual, Navigate::kStde, Navigate::kLayoutFree})
    if (name == navigate_name(n)) return n;
  throw Error("unknown navigation '" + name +
              "': use a (fact), abar (counterfactual), stde or a-nolayout (the fact model without the layout)");
}

const char* stde_form_name(StdeForm f) {
  switch (f) {
    case StdeForm::kPaper: return "paper";
    case StdeForm::kReleased: return "released";
    case StdeForm::kLayout: return "layout";
  }
  return "?";
}

StdeForm stde_form_from_name(const std::string& name) {
  for (auto f : {StdeForm::kPaper, StdeForm::kReleased, StdeForm::kLayout})
    if (name == stde_form_name(f)) return f;
  throw Error("unknown sTDE form '" + name +
              "': use paper (a - s abar), released (a + s (a - abar)) or layout (a - s (a - a_nolayout))");
}

double default_max_weight(StdeForm f) {
  switch (f) {
    case StdeForm::kPaper: return std::numeric_limits<double>::infinity();
    case StdeForm::kReleased: return kReleasedMaxWeight;
    case StdeForm::kLayout: return 1.0;
  }
  return 0.0;
}

torch::Tensor stde_logits(const torch::Tensor& fact, const torch::Tensor& counterfactual, const torch::Tensor& gap,
                          double epsilon, StdeForm form, double max_weight) {
  auto s = torch::relu(gap - epsilon);
  if (std::isfinite(max_weight)) s = s.clamp_max(max_weight);
  s = s.unsqueeze(1);
  switch (form) {
    case StdeForm::kPaper: return fact - s * counterfactual;
    case StdeForm::kReleased: return fact + s * (fact - counterfactual);
    case StdeForm::kLayout: return fact - s * (fact - counterfactual);
  }
  return fact;
}

LstdeAgent::LstdeAgent(LstdeNet fact, LstdeNet counterfactual, LstdeAgentOptions options)
    : fact_(std::move(fact)),
      counterfactual_(counterfactual ? std::move(counterfactual) : fact_),
      options_(std::move(options)),
      device_(parse_device(options_.device)),
      encoder_(fact_->config(), fact_->prior()),
      generator_(at::detail::createCPUGenerator(options_.seed)),
      action_generator_(at::detail::createCPUGenerator(options_.seed * 7919 + 1)) {
  SEGNAV_CHECK(!options_.max_weight || *options_.max_weight >= 0,
               "L-sTDE: sTDE's maximum weight must be >= 0, not " + std::to_string(options_.max_weight.value_or(0)));
  SEGNAV_CHECK(counterfactual_->num_actions() == fact_->num_actions(),
               "L-sTDE: the counterfactual model has another action space than the fact model");
  if (!options_.segmenter.empty()) segmenter_ = seg::Segmenter::load(options_.segmenter, options_.device);
}

std::vector<std::string> LstdeAgent::sensors() const {
  if (!segmenter_) return LstdeObservationEncoder::sensors();
  std::vector<std::string> names{"rgb"};
  for (const auto& n : LstdeObservationEncoder::sensors())
    if (n != "semantic" && n != "detections") names.push_back(n);
  return names;
}

std::vector<std::string> LstdeAgent::privileged() const {
  if (segmenter_) return {};
  return {"semantic", "detections"};
}

const sim::env::ObservationBatch& LstdeAgent::with_predicted_semantics(const sim::env::ObservationBatch& obs) {
  predicted_ = obs;
  const int N = obs.envs, H = obs.height, W = obs.width;
  const auto map = segmenter_->predict(obs.get<std::uint8_t>("rgb").data(), N, H, W);
  sim::env::SensorSpec semantic{"semantic", sim::env::SensorKind::kSemantic, sim::env::SensorType::kUInt8, {H, W, 1}, false};
  sim::env::SensorSpec detections{"detections", sim::env::SensorKind::kDetections, sim::env::SensorType::kInt32,
                                  {sim::kCategoryCount}, false};
  predicted_.sensors["semantic"] = sim::env::SensorBuffer(semantic, N);
  predicted_.sensors["detections"] = sim::env::SensorBuffer(detections, N);
  auto ids = predicted_.get<std::uint8_t>("semantic");
  std::copy(map.begin(), map.end(), ids.begin());
  auto counts = predicted_.get<std::int32_t>("detections");
  const std::size_t pixels = static_cast<std::size_t>(H) * static_cast<std::size_t>(W);
  for (int e = 0; e < N; ++e) {
    const auto n = sim::env::detections_in_category_map(map.data() + static_cast<std::size_t>(e) * pixels, H, W,
                                                        sim::env::kDetectionMinPixels);
    std::copy(n.begin(), n.end(), counts.begin() + static_cast<std::ptrdiff_t>(e) * sim::kCategoryCount);
  }
  return predicted_;
}

std::vector<sim::nav::Action> LstdeAgent::act(const sim::env::ObservationBatch& obs) {
  torch::NoGradGuard no_grad;
  const int N = obs.envs;
  if (!fact_state_.defined() || fact_state_.size(0) != N) {
    fact_state_ = fact_->initial_state(N, device_);
    counterfactual_state_ = counterfactual_->initial_state(N, device_);
    layout_free_state_ = fact_->initial_state(N, device_);
  }
  auto step = encoder_.encode(segmenter_ ? with_predicted_semantics(obs) : obs, device_);
  auto fact = fact_->act(step.input, fact_state_);
  fact_state_ = fact.state;
  torch::Tensor logits = fact.logits;
  // a-bar or a_z-bar, when it is used, runs every step of the episode, so that its recurrent state
  // follows it.
  const bool layout_free = runs_layout_free(options_.navigate, options_.stde_form);
  torch::Tensor other, abar;
  if (layout_free) {
    auto free = fact_->act(encoder_.without_layout(step.input), layout_free_state_);
    layout_free_state_ = free.state;
    other = free.logits;
  }
  if ((!layout_free && options_.navigate != Navigate::kFact) || options_.watch_counterfactual) {
    auto cf = counterfactual_->act(encoder_.counterfactual(step.input, options_.intervention, generator_),
                                   counterfactual_state_);
    counterfactual_state_ = cf.state;
    abar = cf.logits;
    if (!layout_free) other = abar;
  }
  if (options_.navigate == Navigate::kCounterfactual || options_.navigate == Navigate::kLayoutFree) logits = other;
  if (options_.navigate == Navigate::kStde)
    logits = stde_logits(fact.logits, other, torch::tensor(step.gap, torch::kDouble).to(torch::kFloat).to(device_),
                         options_.epsilon, options_.stde_form, options_.effective_max_weight());
  auto probabilities = [](const torch::Tensor& l) {
    return l.defined() ? torch::softmax(l.to(torch::kCPU).to(torch::kDouble), 1).contiguous() : torch::Tensor();
  };
  const auto fact_p = probabilities(fact.logits), abar_p = probabilities(abar);
  auto row_of = [](const torch::Tensor& p, int i) {
    if (!p.defined()) return std::vector<double>();
    const double* d = p.data_ptr<double>() + static_cast<std::ptrdiff_t>(i) * p.size(1);
    return std::vector<double>(d, d + p.size(1));
  };
  auto actions = policy::pick_actions(logits, options_.sample, action_generator_);
  layout_.resize(static_cast<std::size_t>(N));
  for (int i = 0; i < N; ++i) {
    const auto k = static_cast<std::size_t>(i);
    auto& r = layout_[k];
    r.gap = step.gap[k];
    r.goal_row = std::move(step.goal_row[k]);
    r.stde_active = options_.navigate == Navigate::kStde && r.gap > options_.epsilon;
    r.fact_probs = row_of(fact_p, i);
    r.counterfactual_probs = row_of(abar_p, i);
    if (obs.active.empty() || obs.active[k]) {
      gap_sum_ += r.gap;
      ++steps_;
      active_steps_ += r.stde_active;
    }
  }
  return actions;
}

LstdeNet load_lstde_net(const std::string& checkpoint, const std::string& device) {
  const auto meta = read_checkpoint_meta(checkpoint, "lstde");
  const auto config = LstdeConfig::from_json(meta.config);
  SEGNAV_CHECK(config.prior_counts.is_object(), checkpoint + ": the checkpoint carries no layout prior");
  LstdeNet net(config.model, config.layout_prior());
  load_checkpoint(checkpoint, "lstde", *net, nullptr);
  net->to(parse_device(device));
  net->eval();
  return net;
}

void export_lstde(const std::string& checkpoint, const std::string& out) {
  auto net = load_lstde_net(checkpoint, "cpu");
  export_checkpoint(checkpoint, out, "lstde", *net);
}

std::unique_ptr<LstdeAgent> load_lstde_agent(const std::string& checkpoint, const LstdeAgentOptions& options) {
  auto fact = load_lstde_net(checkpoint, options.device);
  LstdeNet counterfactual{nullptr};
  if (!options.counterfactual_checkpoint.empty()) {
    counterfactual = load_lstde_net(options.counterfactual_checkpoint, options.device);
    SEGNAV_CHECK(counterfactual->prior().alpha == fact->prior().alpha,
                 options.counterfactual_checkpoint + ": its layout prior differs from " + checkpoint + "'s");
  }
  return std::make_unique<LstdeAgent>(std::move(fact), std::move(counterfactual), options);
}

}  // namespace segnav::models::lstde
