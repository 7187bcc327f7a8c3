#include "models/rl/trainer.h"

#include <chrono>
#include <deque>
#include <filesystem>
#include <random>
#include <set>
#include <thread>

#include "models/core/torch_runtime.h"
#include "models/policy/goalreacher.h"
#include "models/rl/checkpoint.h"
#include "models/rl/data_parallel.h"
#include "models/rl/ppo.h"
#include "sims/core/check.h"
#include "sims/env/scene_library.h"

namespace segnav::models::rl {
namespace {

using Clock = std::chrono::steady_clock;
double since(Clock::time_point t) { return std::chrono::duration<double>(Clock::now() - t).count(); }

constexpr const char* kModel = "goalreacher";

struct EpisodeRecord {
  double episode_return, success, spl;
};

class Trainer {
 public:
  Trainer(const TrainOptions& options, const TrainHooks& hooks);
  TrainResult run();

 private:
  void make_envs();
  Rollout collect(bool dagger, double beta);
  void set_lr(double lr);
  void save(const std::string& name);
  TrainProgress progress(const std::string& phase, double beta, const UpdateStats& s, double lr) const;

  TrainOptions options_;
  TrainHooks hooks_;
  policy::GoalReacherConfig config_;
  torch::Device device_{torch::kCPU};
  policy::GoalReacherNet net_{nullptr};
  std::unique_ptr<torch::optim::Adam> optimizer_;
  std::unique_ptr<DataParallel> dp_;
  int rank_ = 0, world_ = 1;
  long long step_ = 0, updates_ = 0, start_step_ = 0;
  torch::Generator generator_;
  std::mt19937_64 rng_;
  std::vector<std::string> scenes_;
  std::set<std::string> unusable_;
  long long rotation_ = -1;
  std::unique_ptr<sim::env::VectorEnv> env_;
  torch::Tensor state_;
  std::vector<double> episode_return_;
  std::vector<char> teacher_acted_;
  std::deque<EpisodeRecord> window_;
  PhaseSeconds phases_;
  Clock::time_point start_;
  bool stop_ = false;
  double best_score_ = -1;
  std::string last_checkpoint_;
  TrainProgress last_;
};

Trainer::Trainer(const TrainOptions& options, const TrainHooks& hooks)
    : options_(options), hooks_(hooks), config_(options.config) {
  device_ = parse_device(options.device);
  rank_ = options.distributed.rank;
  world_ = options.distributed.world_size;
  CheckpointMeta meta;
  if (!options.resume.empty()) {
    meta = read_checkpoint_meta(options.resume, kModel);
    const auto saved = policy::GoalReacherConfig::from_json(meta.config);
    if (!options.config_given) config_ = saved;
    SEGNAV_CHECK(saved.to_json()["model"] == config_.to_json()["model"],
                 options.resume + ": its model config differs from the given config's; resume without --config "
                                  "or with the config it was trained with");
  }
  generator_ = at::detail::createCPUGenerator(config_.train.seed * 7919 + static_cast<std::uint64_t>(rank_));
  rng_.seed(config_.train.seed * 104729 + static_cast<std::uint64_t>(rank_));
  torch::manual_seed(config_.train.seed);
  net_ = policy::GoalReacherNet(config_.model);
  net_->to(device_);
  optimizer_ = std::make_unique<torch::optim::Adam>(net_->parameters(), torch::optim::AdamOptions(config_.train.bc_lr).eps(1e-5));
  if (!options.resume.empty()) {
    meta = load_checkpoint(options.resume, kModel, *net_, optimizer_.get());
    step_ = meta.step;
    updates_ = meta.updates;
    best_score_ = meta.metrics.value("best_score", -1.0);
  }
  if (world_ > 1) {
    dp_ = std::make_unique<DataParallel>(options.distributed);
    dp_->broadcast_parameters(net_->parameters());
  }
  scenes_ = sim::env::scene_ids(sim::env::scene_set(config_.train.scenes));
  start_step_ = step_;
}

void Trainer::make_envs() {
  const auto& t = config_.train;
  const long long rotation = t.scene_rotation > 0 ? updates_ / t.scene_rotation : 0;
  if (env_ && rotation == rotation_) return;
  rotation_ = rotation;
  const auto begin = Clock::now();
  env_.reset();
  // A generated scene that cannot host the task (no goal reachable within the start distance)
  // is left out of the rotation, named in the error of the VectorEnv it broke.
  for (int attempt = 0;; ++attempt) {
    std::vector<std::string> usable;
    for (const auto& id : scenes_)
      if (!unusable_.count(id)) usable.push_back(id);
    SEGNAV_CHECK(!usable.empty(), "no scene of '" + t.scenes + "' can host the task");
    sim::env::VectorEnvConfig vc;
    vc.task = config_.task;
    const auto n = static_cast<long long>(usable.size());
    const long long offset = ((rotation * world_ + rank_) * t.envs) % n;
    for (int i = 0; i < t.envs; ++i) vc.scene_ids.push_back(usable[static_cast<std::size_t>((offset + i) % n)]);
    vc.seed = t.seed * 1000003ULL + static_cast<std::uint64_t>(rotation * 7919 + rank_ * 101);
    vc.threads = t.threads;
    try {
      env_ = std::make_unique<sim::env::VectorEnv>(vc);
      break;
    } catch (const Error& e) {
      const std::string message = e.what();
      const std::string id = message.substr(0, message.find(':'));
      if (attempt >= 50 || std::find(vc.scene_ids.begin(), vc.scene_ids.end(), id) == vc.scene_ids.end()) throw;
      unusable_.insert(id);
    }
  }
  phases_.env += since(begin);
  state_ = net_->initial_state(t.envs, device_);
  episode_return_.assign(static_cast<std::size_t>(t.envs), 0.0);
  teacher_acted_.assign(static_cast<std::size_t>(t.envs), 0);
}

Rollout Trainer::collect(bool dagger, double beta) {
  const int T = config_.train.rollout_steps, N = env_->size();
  torch::NoGradGuard no_grad;
  Rollout r;
  r.T = T;
  r.B = N;
  r.state0 = state_.clone();
  std::vector<torch::Tensor> visual, category, previous, starts, features, actions, log_probs, values, rewards, dones, labels;
  std::uniform_real_distribution<double> coin(0, 1);
  const auto long_cpu = torch::TensorOptions().dtype(torch::kLong);
  for (int t = 0; t < T; ++t) {
    auto begin = Clock::now();
    const auto& obs = env_->observations();
    auto in = net_->make_input(obs, device_);
    auto out = net_->act(in, state_);
    state_ = out.state;
    auto log_probs_all = torch::log_softmax(out.logits, 1);
    auto sampled = torch::multinomial(log_probs_all.exp().cpu(), 1, false, generator_).squeeze(1);
    phases_.policy += since(begin);

    begin = Clock::now();
    std::vector<long> label(static_cast<std::size_t>(N));
    for (int i = 0; i < N; ++i) {
      auto a = static_cast<int>(env_->env(i).oracle_action());
      label[static_cast<std::size_t>(i)] = a < net_->num_actions() ? a : 0;
    }
    phases_.teacher += since(begin);

    std::vector<sim::nav::Action> act(static_cast<std::size_t>(N));
    auto taken = torch::empty({N}, long_cpu);
    for (int i = 0; i < N; ++i) {
      const auto k = static_cast<std::size_t>(i);
      long a = sampled[i].item<long>();
      if (dagger && coin(rng_) < beta) {
        a = label[k];
        teacher_acted_[k] = 1;
      }
      taken[i] = a;
      act[k] = policy::to_action(static_cast<int>(a));
    }
    auto taken_dev = taken.to(device_);
    visual.push_back(in.visual);
    category.push_back(in.category);
    previous.push_back(in.previous_action);
    starts.push_back(in.episode_start);
    features.push_back(in.features);
    actions.push_back(taken_dev);
    log_probs.push_back(log_probs_all.gather(1, taken_dev.unsqueeze(1)).squeeze(1));
    values.push_back(out.value);
    labels.push_back(torch::tensor(label, long_cpu).to(device_));

    begin = Clock::now();
    const auto& next = env_->step(act);
    phases_.env += since(begin);
    rewards.push_back(torch::tensor(next.reward).to(device_));
    std::vector<float> done(next.done.begin(), next.done.end());
    dones.push_back(torch::tensor(done).to(device_));
    for (int i = 0; i < N; ++i) {
      const auto k = static_cast<std::size_t>(i);
      episode_return_[k] += next.reward[k];
      if (!next.done[k]) continue;
      if (next.outcome[k]) {
        const auto m = sim::task::compute_metrics(*next.outcome[k], config_.task.success_distance);
        if (!teacher_acted_[k]) {
          window_.push_back({episode_return_[k], m.success, m.spl});
          while (static_cast<int>(window_.size()) > config_.train.metrics_window) window_.pop_front();
        }
        if (rank_ == 0 && hooks_.on_episode) hooks_.on_episode(*next.outcome[k], episode_return_[k]);
      }
      episode_return_[k] = 0;
      teacher_acted_[k] = 0;
    }
    if (rank_ == 0 && hooks_.on_step && !hooks_.on_step(*env_)) stop_ = true;
  }
  auto begin = Clock::now();
  r.last_value = net_->act(net_->make_input(env_->observations(), device_), state_).value;
  phases_.policy += since(begin);
  r.steps = {torch::cat(visual), torch::cat(category), torch::cat(previous), torch::cat(starts), torch::cat(features)};
  r.actions = torch::stack(actions);
  r.log_probs = torch::stack(log_probs);
  r.values = torch::stack(values);
  r.rewards = torch::stack(rewards);
  r.dones = torch::stack(dones);
  r.labels = torch::stack(labels);
  return r;
}

void Trainer::set_lr(double lr) {
  for (auto& group : optimizer_->param_groups()) static_cast<torch::optim::AdamOptions&>(group.options()).lr(lr);
}

TrainProgress Trainer::progress(const std::string& phase, double beta, const UpdateStats& s, double lr) const {
  TrainProgress p;
  p.step = step_;
  p.total_steps = config_.total_steps();
  p.updates = updates_;
  p.phase = phase;
  p.beta = beta;
  p.elapsed_s = since(start_);
  p.steps_per_s = static_cast<double>(step_ - start_step_) / std::max(1e-9, p.elapsed_s);
  p.eta_s = p.steps_per_s > 0 ? static_cast<double>(std::max(0LL, p.total_steps - step_)) / p.steps_per_s : 0;
  for (const auto& e : window_) {
    p.reward += e.episode_return;
    p.success += e.success;
    p.spl += e.spl;
  }
  p.episodes = static_cast<int>(window_.size());
  if (p.episodes > 0) {
    p.reward /= p.episodes;
    p.success /= p.episodes;
    p.spl /= p.episodes;
  }
  p.total_loss = s.total_loss;
  p.policy_loss = s.policy_loss;
  p.value_loss = s.value_loss;
  p.entropy = s.entropy;
  p.accuracy = s.accuracy;
  p.clip_fraction = s.clip_fraction;
  p.learning_rate = lr;
  p.phases = phases_;
  if (dp_) p.phases.allreduce = dp_->seconds();
  return p;
}

void Trainer::save(const std::string& name) {
  if (options_.out_dir.empty() || rank_ != 0) return;
  CheckpointMeta meta;
  meta.model = kModel;
  meta.step = step_;
  meta.updates = updates_;
  meta.config = config_.to_json();
  meta.metrics = last_.to_json();
  meta.metrics["best_score"] = best_score_;
  const auto path = (std::filesystem::path(options_.out_dir) / name).string();
  save_checkpoint(path, meta, *net_, optimizer_.get());
  last_checkpoint_ = path;
  if (hooks_.on_checkpoint) hooks_.on_checkpoint(path, last_);
}

TrainResult Trainer::run() {
  start_ = Clock::now();
  const auto& t = config_.train;
  const long long total = config_.total_steps();
  long long run_updates = 0;
  GradientAverager average;
  if (dp_) average = [this](const std::vector<torch::Tensor>& p) { dp_->average_gradients(p); };
  while (step_ < total && !stop_ && (options_.max_updates < 0 || run_updates < options_.max_updates)) {
    make_envs();
    const bool dagger = step_ < t.dagger_steps;
    const double beta =
        dagger ? std::max(0.0, t.dagger_beta_start * (1.0 - static_cast<double>(step_) /
                                                                std::max(1LL, t.dagger_beta_steps)))
               : 0.0;
    const double lr = dagger ? config_.bc_learning_rate(step_) : t.ppo.lr;
    set_lr(lr);
    net_->train();
    auto rollout = collect(dagger, beta);
    const auto begin = Clock::now();
    const double reduce_before = dp_ ? dp_->seconds() : 0;
    const auto stats = dagger ? bc_update(*net_, *optimizer_, rollout, t.bc_epochs, t.bc_minibatches, t.bc_value_coef,
                                          t.ppo, generator_, average)
                              : ppo_update(*net_, *optimizer_, rollout, t.ppo, generator_, average);
    phases_.learn += since(begin) - ((dp_ ? dp_->seconds() : 0) - reduce_before);
    step_ += static_cast<long long>(rollout.T) * rollout.B * world_;
    ++updates_;
    ++run_updates;
    last_ = progress(dagger ? "dagger" : "ppo", beta, stats, lr);
    // Best = highest SR + SPL over a full window of learner-only episodes.
    const double score = last_.success + last_.spl;
    if (last_.episodes >= t.metrics_window / 2 && beta == 0 && score > best_score_) {
      best_score_ = score;
      save("best.pt");
    }
    if (updates_ % t.checkpoint_every == 0) save("latest.pt");
    if (rank_ == 0 && hooks_.on_update) hooks_.on_update(last_);
  }
  save("latest.pt");
  TrainResult result;
  result.step = step_;
  result.updates = updates_;
  result.seconds = since(start_);
  result.checkpoint = last_checkpoint_;
  result.last = last_;
  return result;
}

}  // namespace

nlohmann::json PhaseSeconds::to_json() const {
  return {{"env", env}, {"policy", policy}, {"teacher", teacher}, {"learn", learn}, {"allreduce", allreduce}};
}

nlohmann::json TrainProgress::to_json() const {
  return {{"step", step},
          {"total_steps", total_steps},
          {"updates", updates},
          {"phase", phase},
          {"beta", beta},
          {"steps_per_s", steps_per_s},
          {"elapsed_s", elapsed_s},
          {"reward", reward},
          {"success", success},
          {"spl", spl},
          {"episodes", episodes},
          {"total_loss", total_loss},
          {"policy_loss", policy_loss},
          {"value_loss", value_loss},
          {"entropy", entropy},
          {"accuracy", accuracy},
          {"clip_fraction", clip_fraction},
          {"learning_rate", learning_rate},
          {"phases", phases.to_json()}};
}

TrainResult train_goalreacher(const TrainOptions& options, const TrainHooks& hooks) {
  Trainer trainer(options, hooks);
  return trainer.run();
}

nlohmann::json bench_train(const policy::GoalReacherConfig& base, const std::vector<int>& world_sizes, int updates,
                           int threads, const std::string& algo) {
  SEGNAV_CHECK(algo == "ppo" || algo == "dagger", "--algo: ppo or dagger");
  SEGNAV_CHECK(updates >= 1, "--updates must be at least 1");
  nlohmann::json runs = nlohmann::json::array();
  for (int world : world_sizes) {
    SEGNAV_CHECK(world >= 1 && world <= 16, "--ranks: 1..16");
    auto config = base;
    if (algo == "ppo") {
      config.train.dagger_steps = 0;
      config.train.ppo_steps = 1LL << 40;
    } else {
      config.train.dagger_steps = 1LL << 40;
      config.train.ppo_steps = 0;
    }
    config.train.scene_rotation = 0;
    config.train.threads = std::max(1, threads / world);
    configure_torch(std::max(1, threads / world));
    const int port = free_loopback_port();
    std::vector<TrainResult> results(static_cast<std::size_t>(world));
    std::vector<std::string> errors(static_cast<std::size_t>(world));
    TrainProgress warm;
    std::vector<std::thread> ranks;
    for (int r = 0; r < world; ++r)
      ranks.emplace_back([&, r] {
        try {
          TrainOptions o;
          o.config = config;
          o.distributed = {world, r, "127.0.0.1", port, 60};
          o.max_updates = updates + 1;
          TrainHooks hooks;
          hooks.on_update = [&](const TrainProgress& p) {
            if (p.updates == 1) warm = p;
          };
          results[static_cast<std::size_t>(r)] = train_goalreacher(o, hooks);
        } catch (const std::exception& e) {
          errors[static_cast<std::size_t>(r)] = e.what();
        }
      });
    for (auto& t : ranks) t.join();
    for (const auto& e : errors) SEGNAV_CHECK(e.empty(), "bench train: " + e);
    const auto& last = results[0].last;
    const double seconds = last.elapsed_s - warm.elapsed_s;
    const long long steps = last.step - warm.step;
    auto split = [&](double a, double b) { return (a - b) / std::max(1e-9, seconds); };
    runs.push_back({{"ranks", world},
                    {"envs_per_rank", config.train.envs},
                    {"rollout_steps", config.train.rollout_steps},
                    {"torch_threads_per_rank", std::max(1, threads / world)},
                    {"updates", updates},
                    {"steps", steps},
                    {"seconds", seconds},
                    {"steps_per_s", static_cast<double>(steps) / std::max(1e-9, seconds)},
                    {"phase_fraction_rank0",
                     {{"env", split(last.phases.env, warm.phases.env)},
                      {"policy", split(last.phases.policy, warm.phases.policy)},
                      {"teacher", split(last.phases.teacher, warm.phases.teacher)},
                      {"learn", split(last.phases.learn, warm.phases.learn)},
                      {"allreduce", split(last.phases.allreduce, warm.phases.allreduce)}}}});
  }
  configure_torch(threads);
  return {{"algo", algo}, {"runs", runs}};
}

std::unique_ptr<sim::env::Agent> load_goalreacher_agent(const std::string& checkpoint, const std::string& device,
                                                        bool sample) {
  const auto meta = read_checkpoint_meta(checkpoint, kModel);
  const auto config = policy::GoalReacherConfig::from_json(meta.config);
  auto dev = parse_device(device);
  policy::GoalReacherNet net(config.model);
  load_checkpoint(checkpoint, kModel, *net, nullptr);
  net->to(dev);
  net->eval();
  return std::make_unique<policy::PolicyAgent>(net.ptr(), dev, sample, 1, kModel);
}

}  // namespace segnav::models::rl
