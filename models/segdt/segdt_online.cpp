#include "models/segdt/segdt_online.h"

#include <torch/torch.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <chrono>
#include <deque>
#include <filesystem>
#include <numeric>
#include <random>
#include <set>

#include "models/core/checkpoint.h"
#include "models/core/torch_runtime.h"
#include "models/policy/goalreacher.h"
#include "models/rl/data_parallel.h"
#include "models/rl/ppo.h"
#include "models/rl/trainer.h"
#include "models/segdt/segdt_agent.h"
#include "models/segdt/segdt_training.h"
#include "models/segdt/trajectory_recorder.h"
#include "sims/core/check.h"
#include "sims/env/scene_library.h"
#include "sims/task/metrics.h"

namespace segnav::models::segdt {
namespace {

using Clock = std::chrono::steady_clock;
using sim::dataset::Trajectory;

double since(Clock::time_point t) { return std::chrono::duration<double>(Clock::now() - t).count(); }

constexpr const char* kRnnFile = "rnn.pt";

// One environment's episode as it is collected. frames.probs holds the RNN's distribution (the
// distillation target); after the rollout's GAE, frames.value holds the return (the value target).
struct Episode {
  Trajectory frames;
  std::vector<float> log_prob;   // the acting policy's log-probability of the executed action
  std::vector<char> by_segdt;    // SegDT drove the step (its PPO surrogate is on these)
  std::vector<float> advantage;  // GAE, from the RNN's critic
  int first_new = 0;             // its first step collected in the current rollout
};

// Success and SPL of the last `capacity` finished episodes.
struct Rolling {
  std::deque<std::pair<double, double>> episodes;
  std::size_t capacity = 100;
  void add(double success, double spl) {
    episodes.emplace_back(success, spl);
    if (episodes.size() > capacity) episodes.pop_front();
  }
  double success() const { return mean(0); }
  double spl() const { return mean(1); }
  double mean(int which) const {
    double sum = 0;
    for (const auto& e : episodes) sum += which == 0 ? e.first : e.second;
    return episodes.empty() ? 0.0 : sum / static_cast<double>(episodes.size());
  }
};

// The rollout's windows over the new steps of each episode: blocks of context_steps aligned to the
// episode's start (as an episode step at inference sees its latest steps), whose earlier steps
// from the previous rollout are context only.
struct EpisodeWindow {
  Window window;
  const Episode* episode;
};

std::vector<EpisodeWindow> rollout_windows(const std::vector<std::vector<Episode>>& touched, int context) {
  std::vector<EpisodeWindow> windows;
  for (const auto& episodes : touched)
    for (const auto& e : episodes) {
      const int steps = e.frames.steps();
      for (int k = e.first_new / context * context; k < steps; k += context)
        windows.push_back({{&e.frames, k, std::min(context, steps - k), std::max(0, e.first_new - k)}, &e});
    }
  return windows;
}

// The environments SegDT drove this rollout (segdt true) or the RNN did, as an index tensor.
torch::Tensor envs_driven_by(const std::vector<char>& by_segdt, bool segdt) {
  std::vector<long> envs;
  for (std::size_t e = 0; e < by_segdt.size(); ++e)
    if ((by_segdt[e] != 0) == segdt) envs.push_back(static_cast<long>(e));
  return torch::tensor(envs, torch::kLong);
}

// The windows' executed actions, behaviour log-probabilities and advantages, as make_batch lays
// steps out, and which steps SegDT drove.
struct SurrogateTargets {
  torch::Tensor taken, on_policy, old_log_prob, advantage;  // [B, T]
};

SurrogateTargets surrogate_targets(const Batch& batch, const std::vector<Window>& chunk,
                                   const std::vector<const Episode*>& of, const torch::Device& device) {
  auto taken = torch::zeros({batch.B, batch.T}, torch::kLong);
  auto on_policy = torch::zeros({batch.B, batch.T}, torch::kBool);
  auto old_log_prob = torch::zeros({batch.B, batch.T}), advantage = torch::zeros({batch.B, batch.T});
  auto taken_at = taken.accessor<long, 2>();
  auto on_policy_at = on_policy.accessor<bool, 2>();
  auto old_at = old_log_prob.accessor<float, 2>(), advantage_at = advantage.accessor<float, 2>();
  for (int i = 0; i < batch.B; ++i) {
    const auto& w = chunk[static_cast<std::size_t>(i)];
    const auto* ep = of[static_cast<std::size_t>(i)];
    for (int k = 0; k < batch.T; ++k) {
      const auto s = static_cast<std::size_t>(w.start + std::min(k, w.length - 1));
      taken_at[i][k] = static_cast<long>(ep->frames.action[s]);
      old_at[i][k] = ep->log_prob[s];
      advantage_at[i][k] = s < ep->advantage.size() ? ep->advantage[s] : 0.f;
      on_policy_at[i][k] = ep->by_segdt[s] != 0;
    }
  }
  return {taken.to(device), on_policy.to(device) & batch.valid, old_log_prob.to(device), advantage.to(device)};
}

// Where each rollout step's GAE results go: (environment, episode index in `touched`, step).
using StepPlace = std::array<int, 3>;

// The online phase (segdt_online.h): the RNN collects, both models learn, rollout by rollout.
class OnlineTrainer {
 public:
  OnlineTrainer(const SegDTTrainOptions& options, const SegDTHooks& hooks);
  SegDTTrainResult train();

 private:
  void resolve_config();
  void load_models();
  void start_envs_if_due();
  std::vector<char> draw_segdt_envs();
  rl::Rollout collect(const std::vector<char>& by_segdt, std::vector<StepPlace>& where);
  void assign_advantages(const rl::Rollout& rollout, const std::vector<char>& by_segdt,
                         const std::vector<StepPlace>& where);
  void update_rnn(const rl::Rollout& rollout, const std::vector<char>& by_segdt);
  struct SegDTUpdate {
    LossTerms sum;  // summed over the optimiser steps
    double ppo_sum = 0;
    int batches = 0;
    SegDTPreview preview;
  };
  SegDTUpdate update_segdt();
  void end_rollout();
  void report(const SegDTUpdate& done);
  void save();

  const SegDTTrainOptions& options_;
  const SegDTHooks& hooks_;
  SegDTConfig config_;
  const bool resuming_;
  const torch::Device device_;
  CheckpointMeta meta_;      // the resumed checkpoint's
  std::string rnn_checkpoint_;
  int rank_ = 0, world_ = 1;
  std::uint64_t stream_ = 0;
  at::Generator generator_, rnn_generator_, act_generator_;
  std::mt19937_64 rng_;
  CheckpointMeta rnn_meta_;
  std::shared_ptr<policy::GoalReacherNetImpl> rnn_;
  sim::task::TaskConfig task_;
  std::shared_ptr<SegDTNetImpl> net_;
  std::unique_ptr<torch::optim::AdamW> optimizer_;
  std::unique_ptr<torch::optim::Adam> rnn_optimizer_;
  long long update_ = 0, env_steps_ = 0, first_ = 0;
  std::vector<torch::Tensor> trainable_, decoder_params_, learned_;
  std::unique_ptr<rl::DataParallel> dp_;
  rl::GradientAverager average_;
  policy::PpoConfig ppo_;  // the RNN's updates; SegDT's surrogate takes its clip
  SegDTTrainResult result_;
  SegDTProgress progress_;
  std::vector<std::string> scenes_;
  std::set<std::string> unusable_;
  std::unique_ptr<sim::env::VectorEnv> envs_;
  std::unique_ptr<SegDTAgent> agent_;
  long long rotation_ = -1;
  torch::Tensor rnn_state_;
  int N_ = 0, T_ = 0, A_ = 0, context_ = 0;
  std::vector<std::vector<Episode>> touched_;  // per environment: the episodes of this rollout, the open one last
  Rolling segdt_episodes_, rnn_episodes_;
  int segdt_driven_ = 0;  // a fixed number of environments per rollout, so that every rank has as many of each
  Clock::time_point start_;
};

OnlineTrainer::OnlineTrainer(const SegDTTrainOptions& options, const SegDTHooks& hooks)
    : options_(options),
      hooks_(hooks),
      config_(options.config),
      resuming_(!options.resume.empty()),
      device_(parse_device(options.device)) {
  resolve_config();
  const auto& o = config_.online;
  rank_ = options.distributed.rank;
  world_ = options.distributed.world_size;
  SEGNAV_CHECK(world_ >= 1 && rank_ >= 0 && rank_ < world_,
               "rank " + std::to_string(rank_) + " of world size " + std::to_string(world_));
  // Every rank draws its own rollouts and windows; rank 0's streams are the single-process ones.
  stream_ = o.seed + static_cast<std::uint64_t>(rank_) * 104729ULL;
  torch::manual_seed(o.seed);
  generator_ = at::detail::createCPUGenerator(stream_ * 7919 + 1);
  rnn_generator_ = at::detail::createCPUGenerator(stream_ * 7919 + 2);
  act_generator_ = at::detail::createCPUGenerator(stream_ * 7919 + 3);
  rng_.seed(stream_);
  load_models();
  ppo_.gamma = o.gamma;
  ppo_.tau = o.tau;
  ppo_.clip = o.clip;
  ppo_.entropy_coef = o.entropy_coef;
  ppo_.lr = o.rnn_lr;
  ppo_.epochs = o.epochs;
  progress_.phase = "online";
  progress_.total_steps = o.updates;
  scenes_ = sim::env::scene_ids(sim::env::scene_set(o.scenes));
  N_ = o.envs;
  T_ = o.rollout_steps;
  A_ = config_.model.num_actions;
  context_ = config_.model.context_steps;
  segdt_driven_ = static_cast<int>(std::lround(o.segdt_acts * N_));
}

// The config to train with (the resumed checkpoint's unless one is given), the model the
// checkpoint holds, and the RNN's checkpoint.
void OnlineTrainer::resolve_config() {
  if (resuming_) {
    meta_ = read_checkpoint_meta(options_.resume, kSegDTModel);
    SEGNAV_CHECK(meta_.metrics.value("phase", "") == "online",
                 options_.resume + ": not an online-phase checkpoint; start the online phase from it with online.init");
    const auto saved = SegDTConfig::from_checkpoint(meta_.config);
    if (!options_.config_given) config_ = saved;
    config_.model = saved.model;
    const auto rnn = std::filesystem::path(options_.resume).parent_path() / kRnnFile;
    SEGNAV_CHECK(std::filesystem::exists(rnn), options_.resume + ": the RNN it trained with, " + rnn.string() + ", is missing");
    rnn_checkpoint_ = rnn.string();
  } else {
    const auto init = read_checkpoint_meta(config_.online.init, kSegDTModel);
    config_.model = SegDTConfig::from_checkpoint(init.config).model;
    rnn_checkpoint_ = config_.online.teacher;
  }
}

// The RNN and its task (rendering RGB too, for SegDT), SegDT, their optimisers and, with several
// ranks, rank 0's parameters everywhere.
void OnlineTrainer::load_models() {
  const auto& o = config_.online;
  rnn_meta_ = read_checkpoint_meta(rnn_checkpoint_, "goalreacher");
  const auto rnn_config = policy::GoalReacherConfig::from_json(rnn_meta_.config);
  rnn_ = std::make_shared<policy::GoalReacherNetImpl>(rnn_config.model);
  SEGNAV_CHECK(rnn_->num_actions() == config_.model.num_actions,
               rnn_checkpoint_ + ": the RNN has " + std::to_string(rnn_->num_actions()) + " actions, SegDT " +
                   std::to_string(config_.model.num_actions));
  task_ = rnn_config.task;
  task_.rgb = true;
  const int R = config_.model.segmenter.resolution;
  SEGNAV_CHECK(task_.camera.width == R && task_.camera.height == R,
               rnn_checkpoint_ + ": its task renders " + std::to_string(task_.camera.width) + "x" +
                   std::to_string(task_.camera.height) + " but SegDT's resolution is " + std::to_string(R));
  task_.validate();

  net_ = std::make_shared<SegDTNetImpl>(config_.model);
  auto schedule = config_.train;
  schedule.lr = o.lr;
  optimizer_ = make_optimizer(*net_, schedule).first;  // a constant rate: the groups keep their factors
  rnn_optimizer_ = std::make_unique<torch::optim::Adam>(rnn_->parameters(),
                                                        torch::optim::AdamOptions(std::max(o.rnn_lr, 1e-12f)));
  if (resuming_) {
    const auto loaded = load_checkpoint(options_.resume, kSegDTModel, *net_, optimizer_.get());
    update_ = loaded.updates;
    env_steps_ = loaded.step;
    load_checkpoint(rnn_checkpoint_, "goalreacher", *rnn_, rnn_optimizer_.get());
  } else {
    load_checkpoint(o.init, kSegDTModel, *net_, nullptr);
    load_checkpoint(rnn_checkpoint_, "goalreacher", *rnn_, nullptr);
  }
  net_->to(device_);
  rnn_->to(device_);
  auto learned = learned_parameters(*net_);
  trainable_ = std::move(learned.rest);
  decoder_params_ = std::move(learned.decoder);
  // DD-PPO: rank 0's parameters everywhere, then one gradient all-reduce per optimiser step of
  // either model.
  learned_ = trainable_;
  learned_.insert(learned_.end(), decoder_params_.begin(), decoder_params_.end());
  if (world_ > 1) {
    dp_ = std::make_unique<rl::DataParallel>(options_.distributed);
    dp_->broadcast_parameters(net_->parameters());
    dp_->broadcast_parameters(rnn_->parameters());
    average_ = [this](const std::vector<torch::Tensor>& parameters) { dp_->average_gradients(parameters); };
  }
}

void OnlineTrainer::save() {
  if (options_.out_dir.empty() || rank_ != 0) return;
  const auto& o = config_.online;
  std::filesystem::create_directories(options_.out_dir);
  CheckpointMeta m;
  m.model = kSegDTModel;
  m.step = env_steps_;
  m.updates = progress_.step = update_;
  m.config = config_.to_json();
  m.metrics = progress_.to_json();
  m.metrics["teacher"] = rnn_checkpoint_;
  m.metrics["init"] = resuming_ ? meta_.metrics.value("init", o.init) : o.init;
  // The RNN first: a latest.pt on disk always has the RNN it trained beside.
  CheckpointMeta r = rnn_meta_;
  r.step = env_steps_;
  r.updates = update_;
  save_checkpoint((std::filesystem::path(options_.out_dir) / kRnnFile).string(), r, *rnn_, rnn_optimizer_.get());
  result_.checkpoint = save_latest_checkpoint(options_.out_dir, m, *net_, optimizer_.get());
  if (hooks_.on_checkpoint) hooks_.on_checkpoint(result_.checkpoint, progress_);
}

// New environments (and a fresh SegDT agent and RNN state) at the start and at every scene
// rotation.
void OnlineTrainer::start_envs_if_due() {
  const auto& o = config_.online;
  const long long r = o.scene_rotation > 0 ? update_ / o.scene_rotation : 0;
  if (envs_ && r == rotation_) return;
  rotation_ = r;
  envs_.reset();
  sim::env::VectorEnvConfig vc;
  vc.task = task_;
  vc.seed = o.seed * 1000003ULL + static_cast<std::uint64_t>(rotation_ * 7919 + rank_ * 101);
  vc.threads = std::max(1, at::get_num_threads());
  envs_ = rl::make_training_envs(vc, scenes_, (rotation_ * world_ + rank_) * N_, N_, unusable_, o.scenes);
  agent_ = std::make_unique<SegDTAgent>(net_, options_.device, "predicted", true, stream_ + static_cast<std::uint64_t>(rotation_));
  rnn_state_ = rnn_->initial_state(N_, device_);
  touched_.assign(static_cast<std::size_t>(N_), std::vector<Episode>(1));
}

// The environments SegDT drives this rollout.
std::vector<char> OnlineTrainer::draw_segdt_envs() {
  std::vector<char> by_segdt(static_cast<std::size_t>(N_), 0);
  std::vector<int> order(static_cast<std::size_t>(N_));
  std::iota(order.begin(), order.end(), 0);
  std::shuffle(order.begin(), order.end(), rng_);
  for (int i = 0; i < segdt_driven_; ++i) by_segdt[static_cast<std::size_t>(order[static_cast<std::size_t>(i)])] = 1;
  return by_segdt;
}

// Collect: the RNN acts on ground-truth masks (and labels every step); SegDT drives the
// environments drawn for it this rollout.
rl::Rollout OnlineTrainer::collect(const std::vector<char>& by_segdt, std::vector<StepPlace>& where) {
  const bool segdt_acting = std::any_of(by_segdt.begin(), by_segdt.end(), [](char d) { return d != 0; });
  rl::RolloutBuilder rollout(T_, N_, rnn_state_.clone());
  where.reserve(static_cast<std::size_t>(T_ * N_));
  net_->eval();
  torch::NoGradGuard no_grad;
  for (int s = 0; s < T_; ++s) {
    const auto& obs = envs_->observations();
    auto in = rnn_->make_input(obs, device_);
    auto out = rnn_->act(in, rnn_state_);
    rnn_state_ = out.state;
    auto rnn_log_probs = torch::log_softmax(out.logits, 1).cpu().contiguous();
    auto rnn_probs = rnn_log_probs.exp().contiguous();
    const auto sampled = torch::multinomial(rnn_probs, 1, false, act_generator_).squeeze(1).contiguous();
    const auto* sampled_action = sampled.data_ptr<long>();
    const auto* log_prob_of = rnn_log_probs.data_ptr<float>();
    std::vector<sim::nav::Action> segdt_actions;
    sim::env::SimulatorAccess sim(*envs_);
    if (segdt_acting) segdt_actions = agent_->drive(sim);
    const auto rnn_values = out.value.cpu().contiguous();
    const auto* value_of = rnn_values.data_ptr<float>();
    std::vector<sim::nav::Action> act(static_cast<std::size_t>(N_));
    std::vector<long> taken(static_cast<std::size_t>(N_));
    std::vector<float> rnn_taken_log_prob(static_cast<std::size_t>(N_));
    for (int e = 0; e < N_; ++e) {
      const auto k = static_cast<std::size_t>(e);
      const bool segdt = by_segdt[k] != 0;
      const long a = segdt ? static_cast<long>(segdt_actions[k]) : sampled_action[e];
      taken[k] = a;
      act[k] = policy::to_action(static_cast<int>(a));
      const float* p = rnn_probs.data_ptr<float>() + e * A_;
      rnn_taken_log_prob[k] = log_prob_of[e * A_ + a];
      const float behaviour = segdt ? std::log(std::max(1e-8f, agent_->last_probs()[k * A_ + static_cast<std::size_t>(a)]))
                                    : rnn_taken_log_prob[k];
      auto& episodes = touched_[k];
      if (obs.episode_start[k] && episodes.back().frames.steps() > 0) episodes.emplace_back();
      auto& ep = episodes.back();
      auto& f = ep.frames;
      where.push_back({e, static_cast<int>(episodes.size()) - 1, f.steps()});
      record_step(f, envs_->env(e), obs, static_cast<int>(e), static_cast<int>(a), p, value_of[e], A_);
      ep.log_prob.push_back(behaviour);
      ep.by_segdt.push_back(segdt);
    }
    rollout.add_step(in, torch::tensor(taken, torch::kLong).to(device_), torch::tensor(rnn_taken_log_prob).to(device_),
                     out.value);

    const auto& next = envs_->step(act);
    env_steps_ += static_cast<long long>(N_) * world_;
    rollout.add_outcome(next.reward, next.done, device_);
    for (int e = 0; e < N_; ++e) {
      const auto k = static_cast<std::size_t>(e);
      auto& ep = touched_[k].back();
      ep.frames.reward.back() = next.reward[k];
      if (!next.done[k] || !next.outcome[k]) continue;
      const auto m = sim::task::compute_metrics(*next.outcome[k], task_.success_distance);
      ep.frames.success = m.success > 0.5f;
      ep.frames.spl = m.spl;
      const auto driven = std::count(ep.by_segdt.begin(), ep.by_segdt.end(), 1);
      if (driven == ep.frames.steps()) segdt_episodes_.add(m.success, m.spl);
      if (driven == 0) rnn_episodes_.add(m.success, m.spl);
    }
  }
  return rollout.finish(rnn_->act(rnn_->make_input(envs_->observations(), device_), rnn_state_).value);
}

// GAE from the RNN's critic, written into the episodes: advantages for SegDT's surrogate, returns
// as its value target.
void OnlineTrainer::assign_advantages(const rl::Rollout& rollout, const std::vector<char>& by_segdt,
                                      const std::vector<StepPlace>& where) {
  const auto& o = config_.online;
  const auto gae = rl::compute_gae(rollout.rewards, rollout.values, rollout.dones, rollout.last_value, o.gamma, o.tau);
  // SegDT's advantages normalised over the steps it drove (its surrogate's only steps), as the
  // RNN's PPO normalises over its own: the RNN's critic expects the RNN's returns, so over all
  // steps SegDT's would be mostly negative.
  auto adv = gae.advantages.cpu();
  if (std::any_of(by_segdt.begin(), by_segdt.end(), [](char d) { return d != 0; })) {
    const auto own = adv.index_select(1, envs_driven_by(by_segdt, true));
    adv = ((adv - own.mean()) / (own.std() + 1e-8)).contiguous();
  }
  const auto ret = gae.returns.cpu().contiguous();
  const auto adv_at = adv.accessor<float, 2>();
  const auto ret_at = ret.accessor<float, 2>();
  for (std::size_t i = 0; i < where.size(); ++i) {
    const int s = static_cast<int>(i) / N_;
    const auto [e, j, step] = where[i];
    auto& ep = touched_[static_cast<std::size_t>(e)][static_cast<std::size_t>(j)];
    ep.advantage.resize(static_cast<std::size_t>(ep.frames.steps()));
    ep.advantage[static_cast<std::size_t>(step)] = adv_at[s][e];
    ep.frames.value[static_cast<std::size_t>(step)] = ret_at[s][e];
  }
}

// The RNN: PPO on the environments it drove.
void OnlineTrainer::update_rnn(const rl::Rollout& rollout, const std::vector<char>& by_segdt) {
  const auto rnn_envs = envs_driven_by(by_segdt, false);
  if (config_.online.rnn_lr <= 0 || rnn_envs.numel() == 0) return;
  rnn_->train();
  const auto stats = rl::ppo_update(*rnn_, *rnn_optimizer_, rollout.select_envs(rnn_envs.to(device_)), ppo_,
                                    rnn_generator_, average_);
  progress_.rnn_policy_loss = stats.policy_loss;
  rnn_->eval();
}

// SegDT: distillation, values, segmentation and PPO on windows of the new steps.
OnlineTrainer::SegDTUpdate OnlineTrainer::update_segdt() {
  const auto& o = config_.online;
  auto windows = rollout_windows(touched_, context_);
  SegDTUpdate done;
  auto& sum = done.sum;
  // Every rank takes as many optimiser steps as the one with the most windows (the others go
  // round their windows again), so that their all-reduces pair up.
  const auto batch_size = static_cast<std::size_t>(o.batch);
  const std::size_t own = (windows.size() + batch_size - 1) / batch_size;
  std::size_t chunks = own;
  if (dp_) {
    std::vector<double> counts(static_cast<std::size_t>(world_), 0.0);
    counts[static_cast<std::size_t>(rank_)] = static_cast<double>(chunks);
    counts = dp_->sum(counts);
    chunks = static_cast<std::size_t>(*std::max_element(counts.begin(), counts.end()));
  }
  for (int epoch = 0; epoch < o.epochs; ++epoch) {
    std::shuffle(windows.begin(), windows.end(), rng_);
    for (std::size_t c = 0; c < chunks; ++c) {
      const std::size_t b0 = c % own * batch_size;
      std::vector<Window> chunk;
      std::vector<const Episode*> of;
      for (std::size_t i = b0; i < std::min(windows.size(), b0 + batch_size); ++i) {
        chunk.push_back(windows[i].window);
        of.push_back(windows[i].episode);
      }
      const auto batch = make_batch(chunk, config_.train.ground_truth_mask_fraction, rng_, device_);
      const auto targets = surrogate_targets(batch, chunk, of, device_);
      double ppo_value = 0;
      // PPO on the steps SegDT drove, its ratio to the probability it acted with. On the RNN's
      // steps the ratio to the RNN's probability is far from 1 wherever the two policies differ,
      // and such a surrogate (tried first) pulled SegDT away from what it had cloned; there the
      // distillation term teaches it.
      const ExtraLoss surrogate = [&](const SequenceOutput& out) -> torch::Tensor {
        const auto rows = targets.on_policy.flatten().nonzero().squeeze(1);
        if (rows.numel() == 0) return torch::zeros({}, out.logits.options());
        const auto flat = [&](const torch::Tensor& x) { return x.flatten(0, 1).index_select(0, rows); };
        const auto loss = rl::ppo_loss(flat(out.logits), flat(out.value), flat(targets.taken),
                                       flat(targets.old_log_prob), flat(targets.advantage), flat(batch.value), ppo_);
        const auto term = loss.policy - o.entropy_coef * loss.entropy;
        ppo_value = term.item<double>();
        return o.ppo_weight * term;
      };
      auto terms = training_loss(*net_, batch, config_.loss, rng_, generator_, surrogate);
      optimizer_->zero_grad();
      terms.total.backward();
      if (average_) average_(learned_);
      torch::nn::utils::clip_grad_norm_(trainable_, config_.train.max_grad_norm);
      torch::nn::utils::clip_grad_norm_(decoder_params_, config_.train.max_grad_norm);
      optimizer_->step();
      sum.action += terms.action;
      sum.value += terms.value;
      sum.segmentation += terms.segmentation;
      sum.accuracy += terms.accuracy;
      sum.goal_iou += terms.goal_iou;
      done.ppo_sum += ppo_value;
      ++done.batches;
      if (c == 0 && epoch == 0) done.preview = preview_of(batch, terms, chunk.front(), update_ + 1);
    }
  }
  return done;
}

// Finished episodes leave; the open ones keep their frames as the next rollout's context.
void OnlineTrainer::end_rollout() {
  for (auto& episodes : touched_) {
    Episode open = std::move(episodes.back());
    open.first_new = open.frames.steps();
    episodes.clear();
    episodes.push_back(std::move(open));
  }
  ++update_;
}

// The update's progress, and the hooks' calls every log_every updates.
void OnlineTrainer::report(const SegDTUpdate& done) {
  const auto& o = config_.online;
  const auto& sum = done.sum;
  progress_.step = update_;
  progress_.env_steps = env_steps_;
  progress_.learning_rate = o.lr;
  const double n = std::max(1, done.batches);
  progress_.action_loss = sum.action / n;
  progress_.value_loss = sum.value / n;
  progress_.segmentation_loss = sum.segmentation / n;
  progress_.ppo_loss = done.ppo_sum / n;
  progress_.loss = config_.loss.action_weight * progress_.action_loss + config_.loss.value_weight * progress_.value_loss +
                   config_.loss.segmentation_weight * progress_.segmentation_loss + o.ppo_weight * progress_.ppo_loss;
  progress_.action_accuracy = sum.accuracy / n;
  progress_.goal_iou = sum.goal_iou / n;
  progress_.segdt_success = segdt_episodes_.success();
  progress_.segdt_spl = segdt_episodes_.spl();
  progress_.segdt_episodes = static_cast<int>(segdt_episodes_.episodes.size());
  progress_.rnn_success = rnn_episodes_.success();
  progress_.rnn_spl = rnn_episodes_.spl();
  progress_.rnn_episodes = static_cast<int>(rnn_episodes_.episodes.size());
  progress_.elapsed_s = since(start_);
  progress_.steps_per_s = static_cast<double>(update_ - first_) / std::max(1e-9, progress_.elapsed_s);
  progress_.eta_s = static_cast<double>(o.updates - update_) / std::max(1e-9, progress_.steps_per_s);
  if (rank_ == 0 && (update_ % o.log_every == 0 || update_ == o.updates)) {
    if (hooks_.on_progress) hooks_.on_progress(progress_);
    if (hooks_.on_preview) hooks_.on_preview(done.preview);
  }
}

SegDTTrainResult OnlineTrainer::train() {
  const auto& o = config_.online;
  start_ = Clock::now();
  first_ = update_;
  net_->train();
  while (update_ < o.updates && (options_.max_steps < 0 || update_ - first_ < options_.max_steps)) {
    bool stop = hooks_.should_stop && hooks_.should_stop();
    if (dp_) stop = dp_->sum({stop ? 1.0 : 0.0})[0] > 0;  // a stop reaches ranks apart: all leave after one update
    if (stop) break;
    start_envs_if_due();
    const auto by_segdt = draw_segdt_envs();
    std::vector<StepPlace> where;
    const auto rollout = collect(by_segdt, where);
    assign_advantages(rollout, by_segdt, where);
    net_->train();
    update_rnn(rollout, by_segdt);
    const auto done = update_segdt();
    end_rollout();
    report(done);
    if (update_ % o.checkpoint_every == 0) save();
  }
  progress_.elapsed_s = since(start_);
  save();
  result_.step = update_;
  result_.seconds = since(start_);
  result_.last = progress_;
  return result_;
}

}  // namespace

SegDTTrainResult train_segdt_online(const SegDTTrainOptions& options, const SegDTHooks& hooks) {
  return OnlineTrainer(options, hooks).train();
}

}  // namespace segnav::models::segdt
