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

#include "models/core/torch_runtime.h"
#include "models/policy/goalreacher.h"
#include "models/rl/checkpoint.h"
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

}  // namespace

SegDTTrainResult train_segdt_online(const SegDTTrainOptions& options, const SegDTHooks& hooks) {
  auto config = options.config;
  const bool resuming = !options.resume.empty();
  const auto device = parse_device(options.device);
  rl::CheckpointMeta meta;
  std::string rnn_checkpoint;
  if (resuming) {
    meta = rl::read_checkpoint_meta(options.resume, kSegDTModel);
    SEGNAV_CHECK(meta.metrics.value("phase", "") == "online",
                 options.resume + ": not an online-phase checkpoint; start the online phase from it with online.init");
    const auto saved = SegDTConfig::from_json(meta.config);
    if (!options.config_given) config = saved;
    config.model = saved.model;
    const auto rnn = std::filesystem::path(options.resume).parent_path() / kRnnFile;
    SEGNAV_CHECK(std::filesystem::exists(rnn), options.resume + ": the RNN it trained with, " + rnn.string() + ", is missing");
    rnn_checkpoint = rnn.string();
  } else {
    const auto init = rl::read_checkpoint_meta(config.online.init, kSegDTModel);
    config.model = SegDTConfig::from_json(init.config).model;
    rnn_checkpoint = config.online.teacher;
  }
  const auto& o = config.online;
  const int rank = options.distributed.rank, world = options.distributed.world_size;
  SEGNAV_CHECK(world >= 1 && rank >= 0 && rank < world, "rank " + std::to_string(rank) + " of world size " + std::to_string(world));
  // Every rank draws its own rollouts and windows; rank 0's streams are the single-process ones.
  const std::uint64_t stream = o.seed + static_cast<std::uint64_t>(rank) * 104729ULL;
  torch::manual_seed(o.seed);
  auto generator = at::detail::createCPUGenerator(stream * 7919 + 1);
  auto rnn_generator = at::detail::createCPUGenerator(stream * 7919 + 2);
  auto act_generator = at::detail::createCPUGenerator(stream * 7919 + 3);
  std::mt19937_64 rng(stream);

  // The RNN and its task (rendering RGB too, for SegDT).
  const auto rnn_meta = rl::read_checkpoint_meta(rnn_checkpoint, "goalreacher");
  const auto rnn_config = policy::GoalReacherConfig::from_json(rnn_meta.config);
  auto rnn = std::make_shared<policy::GoalReacherNetImpl>(rnn_config.model);
  SEGNAV_CHECK(rnn->num_actions() == config.model.num_actions,
               rnn_checkpoint + ": the RNN has " + std::to_string(rnn->num_actions()) + " actions, SegDT " +
                   std::to_string(config.model.num_actions));
  auto task = rnn_config.task;
  task.rgb = true;
  const int R = config.model.segmenter.resolution;
  SEGNAV_CHECK(task.camera.width == R && task.camera.height == R,
               rnn_checkpoint + ": its task renders " + std::to_string(task.camera.width) + "x" +
                   std::to_string(task.camera.height) + " but SegDT's resolution is " + std::to_string(R));
  task.validate();

  auto net = std::make_shared<SegDTNetImpl>(config.model);
  auto schedule = config.train;
  schedule.lr = o.lr;
  auto optimizer = make_optimizer(*net, schedule).first;  // a constant rate: the groups keep their factors
  torch::optim::Adam rnn_optimizer(rnn->parameters(), torch::optim::AdamOptions(std::max(o.rnn_lr, 1e-12f)));
  long long update = 0, env_steps = 0;
  if (resuming) {
    const auto loaded = rl::load_checkpoint(options.resume, kSegDTModel, *net, optimizer.get());
    update = loaded.updates;
    env_steps = loaded.step;
    rl::load_checkpoint(rnn_checkpoint, "goalreacher", *rnn, &rnn_optimizer);
  } else {
    rl::load_checkpoint(o.init, kSegDTModel, *net, nullptr);
    rl::load_checkpoint(rnn_checkpoint, "goalreacher", *rnn, nullptr);
  }
  net->to(device);
  rnn->to(device);
  const auto [trainable, decoder_params] = learned_parameters(*net);
  // DD-PPO: rank 0's parameters everywhere, then one gradient all-reduce per optimiser step of
  // either model.
  std::unique_ptr<rl::DataParallel> dp;
  std::vector<torch::Tensor> learned = trainable;
  learned.insert(learned.end(), decoder_params.begin(), decoder_params.end());
  rl::GradientAverager average;
  if (world > 1) {
    dp = std::make_unique<rl::DataParallel>(options.distributed);
    dp->broadcast_parameters(net->parameters());
    dp->broadcast_parameters(rnn->parameters());
    average = [&dp](const std::vector<torch::Tensor>& parameters) { dp->average_gradients(parameters); };
  }

  policy::PpoConfig ppo;  // the RNN's updates; SegDT's surrogate takes its clip
  ppo.gamma = o.gamma;
  ppo.tau = o.tau;
  ppo.clip = o.clip;
  ppo.entropy_coef = o.entropy_coef;
  ppo.lr = o.rnn_lr;
  ppo.epochs = o.epochs;

  SegDTTrainResult result;
  SegDTProgress progress;
  progress.phase = "online";
  progress.total_steps = o.updates;
  auto save = [&] {
    if (options.out_dir.empty() || rank != 0) return;
    std::filesystem::create_directories(options.out_dir);
    rl::CheckpointMeta m;
    m.model = kSegDTModel;
    m.step = env_steps;
    m.updates = progress.step = update;
    m.config = config.to_json();
    m.metrics = progress.to_json();
    m.metrics["teacher"] = rnn_checkpoint;
    m.metrics["init"] = resuming ? meta.metrics.value("init", o.init) : o.init;
    // The RNN first: a latest.pt on disk always has the RNN it trained beside.
    rl::CheckpointMeta r = rnn_meta;
    r.step = env_steps;
    r.updates = update;
    rl::save_checkpoint((std::filesystem::path(options.out_dir) / kRnnFile).string(), r, *rnn, &rnn_optimizer);
    result.checkpoint = (std::filesystem::path(options.out_dir) / "latest.pt").string();
    rl::save_checkpoint(result.checkpoint, m, *net, optimizer.get());
    if (hooks.on_checkpoint) hooks.on_checkpoint(result.checkpoint, progress);
  };

  const auto scenes = sim::env::scene_ids(sim::env::scene_set(o.scenes));
  std::set<std::string> unusable;
  std::unique_ptr<sim::env::VectorEnv> envs;
  std::unique_ptr<SegDTAgent> agent;
  long long rotation = -1;
  torch::Tensor rnn_state;
  const int N = o.envs, T = o.rollout_steps, A = config.model.num_actions, context = config.model.context_steps;
  std::vector<std::vector<Episode>> touched;  // per environment: the episodes of this rollout, the open one last
  Rolling segdt_episodes, rnn_episodes;
  // A fixed number of environments per rollout, so that every rank has as many of each.
  const int segdt_driven = static_cast<int>(std::lround(o.segdt_acts * N));
  const auto start = Clock::now();
  const long long first = update;
  net->train();
  while (update < o.updates && (options.max_steps < 0 || update - first < options.max_steps)) {
    bool stop = hooks.should_stop && hooks.should_stop();
    if (dp) stop = dp->sum({stop ? 1.0 : 0.0})[0] > 0;  // a stop reaches ranks apart: all leave after one update
    if (stop) break;
    const long long r = o.scene_rotation > 0 ? update / o.scene_rotation : 0;
    if (!envs || r != rotation) {
      rotation = r;
      envs.reset();
      sim::env::VectorEnvConfig vc;
      vc.task = task;
      vc.seed = o.seed * 1000003ULL + static_cast<std::uint64_t>(rotation * 7919 + rank * 101);
      vc.threads = std::max(1, at::get_num_threads());
      envs = rl::make_training_envs(vc, scenes, (rotation * world + rank) * N, N, unusable, o.scenes);
      agent = std::make_unique<SegDTAgent>(net, options.device, "predicted", true, stream + static_cast<std::uint64_t>(rotation));
      rnn_state = rnn->initial_state(N, device);
      touched.assign(static_cast<std::size_t>(N), std::vector<Episode>(1));
    }

    // Collect: the RNN acts on ground-truth masks (and labels every step); SegDT drives the
    // environments drawn for it this rollout.
    std::vector<char> by_segdt(static_cast<std::size_t>(N), 0);
    {
      std::vector<int> order(static_cast<std::size_t>(N));
      std::iota(order.begin(), order.end(), 0);
      std::shuffle(order.begin(), order.end(), rng);
      for (int i = 0; i < segdt_driven; ++i) by_segdt[static_cast<std::size_t>(order[static_cast<std::size_t>(i)])] = 1;
    }
    const bool segdt_acting = std::any_of(by_segdt.begin(), by_segdt.end(), [](char d) { return d != 0; });
    rl::Rollout rollout;
    rollout.T = T;
    rollout.B = N;
    rollout.state0 = rnn_state.clone();
    std::vector<torch::Tensor> visual, category, previous, starts, features, actions, log_probs, values, rewards, dones;
    // (environment, episode index in touched, step) of every rollout step, for the GAE results.
    std::vector<std::array<int, 3>> where;
    where.reserve(static_cast<std::size_t>(T * N));
    net->eval();
    {
      torch::NoGradGuard no_grad;
      for (int s = 0; s < T; ++s) {
        const auto& obs = envs->observations();
        auto in = rnn->make_input(obs, device);
        auto out = rnn->act(in, rnn_state);
        rnn_state = out.state;
        auto rnn_log_probs = torch::log_softmax(out.logits, 1).cpu().contiguous();
        auto rnn_probs = rnn_log_probs.exp().contiguous();
        const auto sampled = torch::multinomial(rnn_probs, 1, false, act_generator).squeeze(1).contiguous();
        const auto* sampled_action = sampled.data_ptr<long>();
        const auto* log_prob_of = rnn_log_probs.data_ptr<float>();
        std::vector<sim::nav::Action> segdt_actions;
        sim::env::SimulatorAccess sim(*envs);
        if (segdt_acting) segdt_actions = agent->drive(sim);
        const auto rnn_values = out.value.cpu().contiguous();
        const auto* value_of = rnn_values.data_ptr<float>();
        std::vector<sim::nav::Action> act(static_cast<std::size_t>(N));
        std::vector<long> taken(static_cast<std::size_t>(N));
        std::vector<float> rnn_taken_log_prob(static_cast<std::size_t>(N));
        for (int e = 0; e < N; ++e) {
          const auto k = static_cast<std::size_t>(e);
          const bool segdt = by_segdt[k] != 0;
          const long a = segdt ? static_cast<long>(segdt_actions[k]) : sampled_action[e];
          taken[k] = a;
          act[k] = policy::to_action(static_cast<int>(a));
          const float* p = rnn_probs.data_ptr<float>() + e * A;
          rnn_taken_log_prob[k] = log_prob_of[e * A + a];
          const float behaviour = segdt ? std::log(std::max(1e-8f, agent->last_probs()[k * A + static_cast<std::size_t>(a)]))
                                        : rnn_taken_log_prob[k];
          auto& episodes = touched[k];
          if (obs.episode_start[k] && episodes.back().frames.steps() > 0) episodes.emplace_back();
          auto& ep = episodes.back();
          auto& f = ep.frames;
          where.push_back({e, static_cast<int>(episodes.size()) - 1, f.steps()});
          record_step(f, envs->env(e), obs, static_cast<int>(e), static_cast<int>(a), p, value_of[e], A);
          ep.log_prob.push_back(behaviour);
          ep.by_segdt.push_back(segdt);
        }
        visual.push_back(in.visual);
        category.push_back(in.category);
        previous.push_back(in.previous_action);
        starts.push_back(in.episode_start);
        features.push_back(in.features);
        actions.push_back(torch::tensor(taken, torch::kLong).to(device));
        log_probs.push_back(torch::tensor(rnn_taken_log_prob).to(device));
        values.push_back(out.value);

        const auto& next = envs->step(act);
        env_steps += static_cast<long long>(N) * world;
        rewards.push_back(torch::tensor(next.reward).to(device));
        dones.push_back(torch::tensor(std::vector<float>(next.done.begin(), next.done.end())).to(device));
        for (int e = 0; e < N; ++e) {
          const auto k = static_cast<std::size_t>(e);
          auto& ep = touched[k].back();
          ep.frames.reward.back() = next.reward[k];
          if (!next.done[k] || !next.outcome[k]) continue;
          const auto m = sim::task::compute_metrics(*next.outcome[k], task.success_distance);
          ep.frames.success = m.success > 0.5f;
          ep.frames.spl = m.spl;
          const auto driven = std::count(ep.by_segdt.begin(), ep.by_segdt.end(), 1);
          if (driven == ep.frames.steps()) segdt_episodes.add(m.success, m.spl);
          if (driven == 0) rnn_episodes.add(m.success, m.spl);
        }
      }
      rollout.last_value = rnn->act(rnn->make_input(envs->observations(), device), rnn_state).value;
    }
    rollout.steps = {torch::cat(visual), torch::cat(category), torch::cat(previous), torch::cat(starts), torch::cat(features)};
    rollout.actions = torch::stack(actions);
    rollout.log_probs = torch::stack(log_probs);
    rollout.values = torch::stack(values);
    rollout.rewards = torch::stack(rewards);
    rollout.dones = torch::stack(dones);
    const auto gae = rl::compute_gae(rollout.rewards, rollout.values, rollout.dones, rollout.last_value, o.gamma, o.tau);
    {
      // SegDT's advantages normalised over the steps it drove (its surrogate's only steps), as the
      // RNN's PPO normalises over its own: the RNN's critic expects the RNN's returns, so over all
      // steps SegDT's would be mostly negative.
      auto adv = gae.advantages.cpu();
      if (segdt_acting) {
        const auto own = adv.index_select(1, envs_driven_by(by_segdt, true));
        adv = ((adv - own.mean()) / (own.std() + 1e-8)).contiguous();
      }
      const auto ret = gae.returns.cpu().contiguous();
      const auto adv_at = adv.accessor<float, 2>();
      const auto ret_at = ret.accessor<float, 2>();
      for (std::size_t i = 0; i < where.size(); ++i) {
        const int s = static_cast<int>(i) / N;
        const auto [e, j, step] = where[i];
        auto& ep = touched[static_cast<std::size_t>(e)][static_cast<std::size_t>(j)];
        ep.advantage.resize(static_cast<std::size_t>(ep.frames.steps()));
        ep.advantage[static_cast<std::size_t>(step)] = adv_at[s][e];
        ep.frames.value[static_cast<std::size_t>(step)] = ret_at[s][e];
      }
    }

    // The RNN: PPO on the environments it drove.
    net->train();
    const auto rnn_envs = envs_driven_by(by_segdt, false);
    if (o.rnn_lr > 0 && rnn_envs.numel() > 0) {
      rnn->train();
      const auto stats = rl::ppo_update(*rnn, rnn_optimizer, rollout.select_envs(rnn_envs.to(device)),
                                        ppo, rnn_generator, average);
      progress.rnn_policy_loss = stats.policy_loss;
      rnn->eval();
    }

    // SegDT: distillation, values, segmentation and PPO on windows of the new steps.
    auto windows = rollout_windows(touched, context);
    LossTerms sum;
    double ppo_sum = 0;
    int batches = 0;
    SegDTPreview preview;
    // Every rank takes as many optimiser steps as the one with the most windows (the others go
    // round their windows again), so that their all-reduces pair up.
    const auto batch_size = static_cast<std::size_t>(o.batch);
    const std::size_t own = (windows.size() + batch_size - 1) / batch_size;
    std::size_t chunks = own;
    if (dp) {
      std::vector<double> counts(static_cast<std::size_t>(world), 0.0);
      counts[static_cast<std::size_t>(rank)] = static_cast<double>(chunks);
      counts = dp->sum(counts);
      chunks = static_cast<std::size_t>(*std::max_element(counts.begin(), counts.end()));
    }
    for (int epoch = 0; epoch < o.epochs; ++epoch) {
      std::shuffle(windows.begin(), windows.end(), rng);
      for (std::size_t c = 0; c < chunks; ++c) {
        const std::size_t b0 = c % own * batch_size;
        std::vector<Window> chunk;
        std::vector<const Episode*> of;
        for (std::size_t i = b0; i < std::min(windows.size(), b0 + batch_size); ++i) {
          chunk.push_back(windows[i].window);
          of.push_back(windows[i].episode);
        }
        const auto batch = make_batch(chunk, config.train.ground_truth_mask_fraction, rng, device);
        // The windows' executed actions, behaviour log-probabilities and advantages, as make_batch
        // lays steps out, and which steps SegDT drove.
        auto taken = torch::zeros({batch.B, batch.T}, torch::kLong);
        auto on_policy = torch::zeros({batch.B, batch.T}, torch::kBool);
        auto old_log_prob = torch::zeros({batch.B, batch.T}), advantage = torch::zeros({batch.B, batch.T});
        {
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
        }
        taken = taken.to(device);
        old_log_prob = old_log_prob.to(device);
        advantage = advantage.to(device);
        on_policy = on_policy.to(device) & batch.valid;
        double ppo_value = 0;
        // PPO on the steps SegDT drove, its ratio to the probability it acted with. On the RNN's
        // steps the ratio to the RNN's probability is far from 1 wherever the two policies differ,
        // and such a surrogate (tried first) pulled SegDT away from what it had cloned; there the
        // distillation term teaches it.
        const ExtraLoss surrogate = [&](const SequenceOutput& out) -> torch::Tensor {
          const auto rows = on_policy.flatten().nonzero().squeeze(1);
          if (rows.numel() == 0) return torch::zeros({}, out.logits.options());
          const auto flat = [&](const torch::Tensor& x) { return x.flatten(0, 1).index_select(0, rows); };
          const auto loss = rl::ppo_loss(flat(out.logits), flat(out.value), flat(taken), flat(old_log_prob), flat(advantage),
                                         flat(batch.value), ppo);
          const auto term = loss.policy - o.entropy_coef * loss.entropy;
          ppo_value = term.item<double>();
          return o.ppo_weight * term;
        };
        auto terms = training_loss(*net, batch, config.loss, rng, generator, surrogate);
        optimizer->zero_grad();
        terms.total.backward();
        if (average) average(learned);
        torch::nn::utils::clip_grad_norm_(trainable, config.train.max_grad_norm);
        torch::nn::utils::clip_grad_norm_(decoder_params, config.train.max_grad_norm);
        optimizer->step();
        sum.action += terms.action;
        sum.value += terms.value;
        sum.segmentation += terms.segmentation;
        sum.accuracy += terms.accuracy;
        sum.goal_iou += terms.goal_iou;
        ppo_sum += ppo_value;
        ++batches;
        if (c == 0 && epoch == 0) preview = preview_of(batch, terms, chunk.front(), update + 1);
      }
    }
    // Finished episodes leave; the open ones keep their frames as the next rollout's context.
    for (auto& episodes : touched) {
      Episode open = std::move(episodes.back());
      open.first_new = open.frames.steps();
      episodes.clear();
      episodes.push_back(std::move(open));
    }
    ++update;

    progress.step = update;
    progress.env_steps = env_steps;
    progress.learning_rate = o.lr;
    const double n = std::max(1, batches);
    progress.action_loss = sum.action / n;
    progress.value_loss = sum.value / n;
    progress.segmentation_loss = sum.segmentation / n;
    progress.ppo_loss = ppo_sum / n;
    progress.loss = config.loss.action_weight * progress.action_loss + config.loss.value_weight * progress.value_loss +
                    config.loss.segmentation_weight * progress.segmentation_loss + o.ppo_weight * progress.ppo_loss;
    progress.action_accuracy = sum.accuracy / n;
    progress.goal_iou = sum.goal_iou / n;
    progress.segdt_success = segdt_episodes.success();
    progress.segdt_spl = segdt_episodes.spl();
    progress.segdt_episodes = static_cast<int>(segdt_episodes.episodes.size());
    progress.rnn_success = rnn_episodes.success();
    progress.rnn_spl = rnn_episodes.spl();
    progress.rnn_episodes = static_cast<int>(rnn_episodes.episodes.size());
    progress.elapsed_s = since(start);
    progress.steps_per_s = static_cast<double>(update - first) / std::max(1e-9, progress.elapsed_s);
    progress.eta_s = static_cast<double>(o.updates - update) / std::max(1e-9, progress.steps_per_s);
    if (rank == 0 && (update % o.log_every == 0 || update == o.updates)) {
      if (hooks.on_progress) hooks.on_progress(progress);
      if (hooks.on_preview) hooks.on_preview(preview);
    }
    if (update % o.checkpoint_every == 0) save();
  }
  progress.elapsed_s = since(start);
  save();
  result.step = update;
  result.seconds = since(start);
  result.last = progress;
  return result;
}

}  // namespace segnav::models::segdt
