#include "models/rl/trainer.h"

#include <atomic>
#include <chrono>
#include <condition_variable>
#include <mutex>
#include <optional>
#include <deque>
#include <filesystem>
#include <random>
#include <set>
#include <thread>

#include "models/core/checkpoint.h"
#include "models/core/torch_runtime.h"
#include "models/policy/goalreacher.h"
#include "models/rl/data_parallel.h"
#include "models/rl/policy_training.h"
#include "models/rl/ppo.h"
#include "sims/core/check.h"
#include "sims/env/cue_explorer.h"
#include "sims/env/frontier_explorer.h"
#include "sims/env/scene_library.h"

namespace segnav::models::rl {
namespace {

using Clock = std::chrono::steady_clock;
double since(Clock::time_point t) { return std::chrono::duration<double>(Clock::now() - t).count(); }

constexpr const char* kModel = "goalreacher";

// The actor's and learner's parameters are the same list in the same order.
void copy_tensors(const std::vector<torch::Tensor>& to, const std::vector<torch::Tensor>& from) {
  torch::NoGradGuard no_grad;
  for (std::size_t i = 0; i < to.size(); ++i) to[i].copy_(from[i]);
}

struct EpisodeRecord {
  double episode_return, success, spl;
};

// One rollout with what the learner needs to know of how it was collected: the schedule at the
// step it started (a function of the rollout's index, so overlapped and serial runs agree), the
// learner-driven episodes it finished, and the actor's time.
struct Collected {
  Rollout rollout;
  bool dagger = false;
  double beta = 0, lr = 0;
  std::vector<EpisodeRecord> episodes;
  PhaseSeconds phases;
  bool stop = false;  // on_step asked to stop
};

class Trainer {
 public:
  Trainer(const PolicyFamily& family, const TrainRun& options, const TrainHooks& hooks);
  TrainResult run();

 private:
  long long steps_per_update() const {
    return static_cast<long long>(train_.rollout_steps) * train_.envs * world_;
  }
  long long updates_in_run() const;  // this run's updates, by the schedule and max_updates
  void make_envs(long long update);
  Collected collect(policy::RecurrentPolicy& net, long long update);
  void run_actor(long long count);
  void learn(Collected& c);
  void set_lr(double lr);
  void save(const std::string& name);
  // Whether any rank stopped (a stop reaches ranks at different steps): every rank leaves the loop
  // after the same update, so none waits in a collective for one that left.
  bool stop_agreed(bool stop) { return dp_ ? dp_->sum({stop ? 1.0 : 0.0})[0] > 0 : stop; }
  TrainProgress progress(const std::string& phase, double beta, const UpdateStats& s, double lr) const;

  PolicyFamily family_;
  TrainRun options_;
  TrainHooks hooks_;
  const policy::TrainScheduleConfig& train_ = family_.train;
  torch::Device device_{torch::kCPU};
  std::shared_ptr<policy::RecurrentPolicy> net_;
  std::unique_ptr<torch::optim::Adam> optimizer_;
  std::unique_ptr<DataParallel> dp_;
  int rank_ = 0, world_ = 1;
  long long step_ = 0, updates_ = 0, start_step_ = 0, start_updates_ = 0;
  torch::Generator learn_generator_;
  std::deque<EpisodeRecord> window_;
  PhaseSeconds phases_;
  Clock::time_point start_;
  double best_score_ = -1;
  std::string last_checkpoint_;
  TrainProgress last_;

  // The actor's side: environments and the recurrent state that runs across rollouts, the
  // sampling generators, and (overlap) its own copy of the network.
  torch::Generator act_generator_;
  std::mt19937_64 rng_;
  std::vector<std::string> scenes_;
  std::set<std::string> unusable_;
  long long rotation_ = -1;
  std::unique_ptr<sim::env::VectorEnv> env_;
  torch::Tensor state_;
  std::vector<double> episode_return_;
  std::vector<char> teacher_acted_;
  std::vector<sim::env::CueExplorer> cue_explorers_;  // train.teacher "layout_explorer"
  std::vector<sim::env::FrontierExplorer> frontier_explorers_;  // train.teacher "frontier_explorer"
  std::shared_ptr<policy::RecurrentPolicy> actor_net_;

  // Overlap hand-over: one rollout slot, and the parameters after each update with their version
  // (= updates done in this run).
  std::mutex mutex_;
  std::condition_variable changed_;
  std::optional<Collected> slot_;
  std::vector<torch::Tensor> published_;
  long long version_ = 0;
  bool actor_done_ = false, learner_done_ = false;
  std::exception_ptr actor_error_;
};

Trainer::Trainer(const PolicyFamily& family, const TrainRun& options, const TrainHooks& hooks)
    : family_(family), options_(options), hooks_(hooks) {
  SEGNAV_CHECK(train_.teacher != "layout_explorer" || !family_.teacher_cues.empty(),
               "train.teacher \"layout_explorer\" needs a layout prior, which model " + family_.model +
                   " does not have (L-sTDE's does)");
  device_ = parse_device(options.device);
  rank_ = options.distributed.rank;
  world_ = options.distributed.world_size;
  act_generator_ = at::detail::createCPUGenerator(train_.seed * 7919 + static_cast<std::uint64_t>(rank_));
  learn_generator_ = at::detail::createCPUGenerator(train_.seed * 6007 + static_cast<std::uint64_t>(rank_));
  rng_.seed(train_.seed * 104729 + static_cast<std::uint64_t>(rank_));
  torch::manual_seed(train_.seed);
  net_ = family_.make_network(!train_.overlap);
  net_->to(device_);
  optimizer_ = std::make_unique<torch::optim::Adam>(net_->parameters(), torch::optim::AdamOptions(train_.bc_lr).eps(1e-5));
  if (!options.resume.empty()) {
    const auto meta = load_checkpoint(options.resume, family_.model, *net_, optimizer_.get());
    step_ = meta.step;
    updates_ = meta.updates;
    best_score_ = meta.metrics.value("best_score", -1.0);
  }
  if (world_ > 1) {
    dp_ = std::make_unique<DataParallel>(options.distributed);
    dp_->broadcast_parameters(net_->parameters());
  }
  if (train_.overlap) {
    actor_net_ = family_.make_network(true);
    actor_net_->to(device_);
    torch::NoGradGuard no_grad;
    for (const auto& p : net_->parameters()) published_.push_back(p.detach().clone());
  }
  scenes_ = sim::env::scene_ids(sim::env::scene_set(train_.scenes));
  start_step_ = step_;
  start_updates_ = updates_;
}

long long Trainer::updates_in_run() const {
  const long long left = std::max(0LL, train_.total_steps() - start_step_);
  long long n = (left + steps_per_update() - 1) / steps_per_update();
  if (options_.max_updates >= 0) n = std::min(n, options_.max_updates);
  return n;
}

void Trainer::make_envs(long long update) {
  const auto& t = train_;
  const long long rotation = t.scene_rotation > 0 ? update / t.scene_rotation : 0;
  if (env_ && rotation == rotation_) return;
  rotation_ = rotation;
  env_.reset();
  sim::env::VectorEnvConfig vc;
  vc.task = family_.task;
  vc.sensors = family_.sensors;
  vc.seed = t.seed * 1000003ULL + static_cast<std::uint64_t>(rotation * 7919 + rank_ * 101);
  // Overlapped, the learner runs beside the actor: the environments get half of the threads
  // (on 2 cores, one: 830 env steps/s, steady; with two, runs swung between 540 and 870).
  vc.threads = t.overlap ? std::max(1, t.threads / 2) : t.threads;
  env_ = make_training_envs(vc, scenes_, (rotation * world_ + rank_) * t.envs, t.envs, unusable_, t.scenes);
  state_ = net_->initial_state(t.envs, device_);
  episode_return_.assign(static_cast<std::size_t>(t.envs), 0.0);
  teacher_acted_.assign(static_cast<std::size_t>(t.envs), 0);
  cue_explorers_.assign(static_cast<std::size_t>(t.envs), {});
  frontier_explorers_.clear();
  frontier_explorers_.resize(static_cast<std::size_t>(t.envs));
}

Collected Trainer::collect(policy::RecurrentPolicy& net, long long update) {
  const auto& t = train_;
  Collected c;
  const long long at_step = start_step_ + (update - start_updates_) * steps_per_update();
  c.dagger = at_step < t.dagger_steps;
  c.beta = c.dagger ? std::max(0.0, t.dagger_beta_start * (1.0 - static_cast<double>(at_step) /
                                                                    std::max(1LL, t.dagger_beta_steps)))
                    : 0.0;
  c.lr = c.dagger ? t.bc_learning_rate(at_step) : t.ppo.lr;
  auto begin = Clock::now();
  make_envs(update);
  c.phases.env += since(begin);

  const int T = t.rollout_steps, N = env_->size();
  torch::NoGradGuard no_grad;
  RolloutBuilder rollout(T, N, state_.clone());
  std::uniform_real_distribution<double> coin(0, 1);
  const bool exploring = t.teacher == "explorer", cue_guided = t.teacher == "layout_explorer",
             frontier = t.teacher == "frontier_explorer";
  const auto long_cpu = torch::TensorOptions().dtype(torch::kLong);
  for (int step = 0; step < T && !c.stop; ++step) {
    begin = Clock::now();
    const auto& obs = env_->observations();
    auto in = net.make_input(obs, device_);
    auto out = net.act(in, state_);
    state_ = out.state;
    auto log_probs_all = torch::log_softmax(out.logits, 1);
    auto sampled = torch::multinomial(log_probs_all.exp().cpu(), 1, false, act_generator_).squeeze(1);
    c.phases.policy += since(begin);

    begin = Clock::now();
    // Labels train only the DAgger phase (bc_update); PPO's rollouts skip the teacher.
    std::vector<long> label(static_cast<std::size_t>(N), 0);
    for (int i = 0; i < N && c.dagger; ++i) {
      auto& env = env_->env(i);
      const auto a = static_cast<int>(
          cue_guided ? cue_explorers_[static_cast<std::size_t>(i)].next_action(
                           env, family_.teacher_cues[static_cast<std::size_t>(env.goal_category())], t.teacher_stop_distance)
          : frontier  ? frontier_explorers_[static_cast<std::size_t>(i)].next_action(env)
          : exploring ? env.exploring_oracle_action(t.teacher_stop_distance)
                      : env.oracle_action());
      label[static_cast<std::size_t>(i)] = a < net.num_actions() ? a : 0;
    }
    c.phases.teacher += since(begin);

    std::vector<sim::nav::Action> act(static_cast<std::size_t>(N));
    auto taken = torch::empty({N}, long_cpu);
    auto* taken_data = taken.data_ptr<long>();
    const auto* sampled_data = sampled.data_ptr<long>();
    for (int i = 0; i < N; ++i) {
      const auto k = static_cast<std::size_t>(i);
      long a = sampled_data[i];
      if (c.dagger && coin(rng_) < c.beta) {
        a = label[k];
        teacher_acted_[k] = 1;
      }
      taken_data[i] = a;
      act[k] = policy::to_action(static_cast<int>(a));
    }
    auto taken_dev = taken.to(device_);
    rollout.add_step(in, taken_dev, log_probs_all.gather(1, taken_dev.unsqueeze(1)).squeeze(1), out.value,
                     torch::tensor(label, long_cpu).to(device_));

    begin = Clock::now();
    const auto& next = env_->step(act);
    c.phases.env += since(begin);
    rollout.add_outcome(next.reward, next.done, device_);
    for (int i = 0; i < N; ++i) {
      const auto k = static_cast<std::size_t>(i);
      episode_return_[k] += next.reward[k];
      if (!next.done[k]) continue;
      if (next.outcome[k]) {
        const auto m = sim::task::compute_metrics(*next.outcome[k], family_.task.success_distance);
        if (!teacher_acted_[k]) c.episodes.push_back({episode_return_[k], m.success, m.spl});
        if (rank_ == 0 && hooks_.on_episode) hooks_.on_episode(*next.outcome[k], episode_return_[k]);
      }
      episode_return_[k] = 0;
      teacher_acted_[k] = 0;
    }
    if (rank_ == 0 && hooks_.on_step && !hooks_.on_step(*env_)) c.stop = true;
    if (hooks_.stop_requested && hooks_.stop_requested()) c.stop = true;
  }
  if (c.stop) return c;  // an incomplete rollout is not learned from
  begin = Clock::now();
  c.rollout = rollout.finish(net.act(net.make_input(env_->observations(), device_), state_).value);
  c.phases.policy += since(begin);
  return c;
}

// The actor thread (overlap): rollout k acts with the parameters after update k - 1 (k = 0 and 1
// with the initial ones). It takes them just before handing rollout k - 1 over: the learner cannot
// have gone further by then, so which parameters act is fixed by k alone, as in a serial run.
void Trainer::run_actor(long long count) {
  try {
    set_calling_thread_torch_threads(1);
    {
      std::lock_guard<std::mutex> lock(mutex_);
      copy_tensors(actor_net_->parameters(), published_);
    }
    for (long long k = 0; k < count; ++k) {
      Collected c = collect(*actor_net_, start_updates_ + k);
      const bool stop = c.stop;
      const auto begin = Clock::now();
      std::unique_lock<std::mutex> lock(mutex_);
      changed_.wait(lock, [&] { return learner_done_ || (!slot_ && version_ >= k); });
      if (learner_done_) break;
      c.phases.wait_params += since(begin);
      copy_tensors(actor_net_->parameters(), published_);
      slot_ = std::move(c);
      changed_.notify_all();
      if (stop) break;
    }
  } catch (...) {
    std::lock_guard<std::mutex> lock(mutex_);
    actor_error_ = std::current_exception();
  }
  std::lock_guard<std::mutex> lock(mutex_);
  actor_done_ = true;
  changed_.notify_all();
}

void Trainer::learn(Collected& c) {
  const auto& t = train_;
  phases_ += c.phases;
  for (const auto& e : c.episodes) {
    window_.push_back(e);
    while (static_cast<int>(window_.size()) > t.metrics_window) window_.pop_front();
  }
  set_lr(c.lr);
  net_->train();
  GradientAverager average;
  if (dp_) average = [this](const std::vector<torch::Tensor>& p) { dp_->average_gradients(p); };
  const auto begin = Clock::now();
  const double reduce_before = dp_ ? dp_->seconds() : 0;
  const auto stats = c.dagger ? bc_update(*net_, *optimizer_, c.rollout, t.bc_epochs, t.bc_minibatches,
                                          t.bc_value_coef, t.ppo, learn_generator_, average)
                              : ppo_update(*net_, *optimizer_, c.rollout, t.ppo, learn_generator_, average);
  phases_.learn += since(begin) - ((dp_ ? dp_->seconds() : 0) - reduce_before);
  step_ += steps_per_update();
  ++updates_;
  last_ = progress(c.dagger ? "dagger" : "ppo", c.beta, stats, c.lr);
  // Best = highest SR + SPL over a full window of learner-only episodes.
  const double score = last_.success + last_.spl;
  if (last_.episodes >= t.metrics_window / 2 && c.beta == 0 && score > best_score_) {
    best_score_ = score;
    save("best.pt");
  }
  if (updates_ % t.checkpoint_every == 0) save("latest.pt");
  if (rank_ == 0 && hooks_.on_update) hooks_.on_update(last_);
}

void Trainer::set_lr(double lr) {
  for (auto& group : optimizer_->param_groups()) static_cast<torch::optim::AdamOptions&>(group.options()).lr(lr);
}

TrainProgress Trainer::progress(const std::string& phase, double beta, const UpdateStats& s, double lr) const {
  TrainProgress p;
  p.step = step_;
  p.total_steps = train_.total_steps();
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
  meta.model = family_.model;
  meta.step = step_;
  meta.updates = updates_;
  meta.config = family_.config;
  meta.metrics = last_.to_json();
  meta.metrics["best_score"] = best_score_;
  const auto path = (std::filesystem::path(options_.out_dir) / name).string();
  save_checkpoint(path, meta, *net_, optimizer_.get());
  last_checkpoint_ = path;
  if (hooks_.on_checkpoint) hooks_.on_checkpoint(path, last_);
}

TrainResult Trainer::run() {
  start_ = Clock::now();
  const long long count = updates_in_run();
  if (!train_.overlap) {
    for (long long k = 0; k < count; ++k) {
      Collected c = collect(*net_, start_updates_ + k);
      if (stop_agreed(c.stop)) break;
      learn(c);
    }
  } else {
    // Actor and learner both call BLAS; OpenBLAS's own threads, spinning between their calls,
    // would take the cores from the environments (one BLAS thread: 870 env steps/s against 560).
    struct BlasThreads {
      int before = set_blas_threads(1);
      ~BlasThreads() {
        if (before > 0) set_blas_threads(before);
      }
    } blas;
    std::thread actor([this, count] { run_actor(count); });
    // The learner stops the actor on the way out, whether it finished, was stopped or failed.
    struct Join {
      Trainer& t;
      std::thread& actor;
      ~Join() {
        {
          std::lock_guard<std::mutex> lock(t.mutex_);
          t.learner_done_ = true;
        }
        t.changed_.notify_all();
        actor.join();
      }
    } join{*this, actor};
    for (long long k = 0; k < count; ++k) {
      const auto begin = Clock::now();
      std::unique_lock<std::mutex> lock(mutex_);
      changed_.wait(lock, [&] { return slot_.has_value() || actor_done_; });
      phases_.wait_rollout += since(begin);
      if (!slot_) break;
      Collected c = std::move(*slot_);
      slot_.reset();
      lock.unlock();
      if (stop_agreed(c.stop)) break;
      learn(c);
      lock.lock();
      copy_tensors(published_, net_->parameters());
      version_ = updates_ - start_updates_;
      changed_.notify_all();
    }
    std::lock_guard<std::mutex> lock(mutex_);
    if (actor_error_) std::rethrow_exception(actor_error_);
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

PhaseSeconds& PhaseSeconds::operator+=(const PhaseSeconds& o) {
  env += o.env;
  policy += o.policy;
  teacher += o.teacher;
  learn += o.learn;
  allreduce += o.allreduce;
  wait_rollout += o.wait_rollout;
  wait_params += o.wait_params;
  return *this;
}

nlohmann::json PhaseSeconds::to_json() const {
  return {{"env", env},           {"policy", policy},           {"teacher", teacher},
          {"learn", learn},       {"allreduce", allreduce},     {"wait_rollout", wait_rollout},
          {"wait_params", wait_params}};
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

std::unique_ptr<sim::env::VectorEnv> make_training_envs(sim::env::VectorEnvConfig config,
                                                       const std::vector<std::string>& scenes, long long offset,
                                                       int count, std::set<std::string>& unusable,
                                                       const std::string& scene_set) {
  // A generated scene that cannot host the task (no goal reachable within the start distance)
  // is left out, named in the error of the VectorEnv it broke.
  for (int attempt = 0;; ++attempt) {
    std::vector<std::string> usable;
    for (const auto& id : scenes)
      if (!unusable.count(id)) usable.push_back(id);
    SEGNAV_CHECK(!usable.empty(), "no scene of '" + scene_set + "' can host the task");
    const auto n = static_cast<long long>(usable.size());
    config.scene_ids.clear();
    for (int i = 0; i < count; ++i) config.scene_ids.push_back(usable[static_cast<std::size_t>((offset + i) % n)]);
    try {
      return std::make_unique<sim::env::VectorEnv>(config);
    } catch (const Error& e) {
      const std::string message = e.what();
      const std::string id = message.substr(0, message.find(':'));
      if (attempt >= 50 || std::find(config.scene_ids.begin(), config.scene_ids.end(), id) == config.scene_ids.end()) throw;
      unusable.insert(id);
    }
  }
}

nlohmann::json checkpoint_config(const std::string& resume, const std::string& model, const nlohmann::json& given,
                                 bool config_given) {
  if (resume.empty()) return given;
  const auto saved = read_checkpoint_meta(resume, model).config;
  if (!config_given) return saved;
  SEGNAV_CHECK(saved.value("model", nlohmann::json()) == given.value("model", nlohmann::json()),
               resume + ": its model config differs from the given config's; resume without --config "
                        "or with the config it was trained with");
  return given;
}

TrainResult train_policy(const PolicyFamily& family, const TrainRun& run, const TrainHooks& hooks) {
  Trainer trainer(family, run, hooks);
  return trainer.run();
}

TrainResult train_goalreacher(const TrainOptions& options, const TrainHooks& hooks) {
  // Parsed again: a checkpoint's config is validated like a given one.
  const auto config = policy::GoalReacherConfig::from_json(
      checkpoint_config(options.resume, kModel, options.config.to_json(), options.config_given));
  PolicyFamily family;
  family.model = kModel;
  family.train = config.train;
  family.task = config.task;
  family.config = config.to_json();
  family.make_network = [model = config.model](bool) { return std::make_shared<policy::GoalReacherNetImpl>(model); };
  return train_policy(family, options, hooks);
}

nlohmann::json bench_train(const policy::GoalReacherConfig& base, const std::vector<int>& world_sizes, int updates,
                           int threads, const std::string& algo, const std::string& init) {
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
    // Rank 0's progress and one clock, read when its first (warm-up) and last updates end; the
    // ranks are in step through the all-reduce of every update.
    TrainProgress warm, last;
    Clock::time_point warm_at, last_at;
    std::atomic<long long> episodes = 0;  // counted by the actor thread when overlapped
    long long warm_episodes = 0;
    std::vector<std::thread> ranks;
    for (int r = 0; r < world; ++r)
      ranks.emplace_back([&, r] {
        try {
          TrainOptions o;
          o.config = config;
          o.distributed = {world, r, "127.0.0.1", port, 60};
          o.resume = init;
          TrainHooks hooks;
          long long first_update = -1;
          hooks.on_update = [&](const TrainProgress& p) {
            if (first_update < 0) {
              first_update = p.updates;
              warm = p;
              warm_at = Clock::now();
              warm_episodes = episodes;
            }
            last = p;
            last_at = Clock::now();
          };
          hooks.on_episode = [&](const sim::task::EpisodeOutcome&, double) { ++episodes; };
          o.max_updates = updates + 1;
          results[static_cast<std::size_t>(r)] = train_goalreacher(o, hooks);
        } catch (const std::exception& e) {
          errors[static_cast<std::size_t>(r)] = e.what();
        }
      });
    for (auto& t : ranks) t.join();
    for (const auto& e : errors) SEGNAV_CHECK(e.empty(), "bench train: " + e);
    const double seconds = std::chrono::duration<double>(last_at - warm_at).count();
    const long long steps = last.step - warm.step;
    auto split = [&](double a, double b) { return (a - b) / std::max(1e-9, seconds); };
    const auto& lp = last.phases;
    const auto& wp = warm.phases;
    const long long rank0_steps = steps / world;
    runs.push_back({{"ranks", world},
                    {"envs_per_rank", config.train.envs},
                    {"rollout_steps", config.train.rollout_steps},
                    {"overlap", config.train.overlap},
                    {"env_threads_per_rank",
                     config.train.overlap ? std::max(1, config.train.threads / 2) : config.train.threads},
                    {"torch_threads_per_rank", std::max(1, threads / world)},
                    {"updates", updates},
                    {"steps", steps},
                    {"seconds", seconds},
                    {"steps_per_s", static_cast<double>(steps) / std::max(1e-9, seconds)},
                    {"mean_episode_steps", static_cast<double>(rank0_steps) /
                                               std::max(1LL, episodes - warm_episodes)},
                    {"phase_fraction_rank0",
                     {{"env", split(lp.env, wp.env)},
                      {"policy", split(lp.policy, wp.policy)},
                      {"teacher", split(lp.teacher, wp.teacher)},
                      {"learn", split(lp.learn, wp.learn)},
                      {"allreduce", split(lp.allreduce, wp.allreduce)},
                      {"wait_rollout", split(lp.wait_rollout, wp.wait_rollout)},
                      {"wait_params", split(lp.wait_params, wp.wait_params)}}}});
  }
  configure_torch(threads);
  return {{"algo", algo}, {"init", init.empty() ? "random" : init}, {"runs", runs}};
}

std::unique_ptr<sim::env::Agent> load_goalreacher_agent(const std::string& checkpoint, const std::string& device,
                                                        bool sample, float stop_confidence) {
  const auto meta = read_checkpoint_meta(checkpoint, kModel);
  const auto config = policy::GoalReacherConfig::from_json(meta.config);
  auto dev = parse_device(device);
  policy::GoalReacherNet net(config.model);
  load_checkpoint(checkpoint, kModel, *net, nullptr);
  net->to(dev);
  net->eval();
  return std::make_unique<policy::PolicyAgent>(net.ptr(), dev, sample, 1, kModel, stop_confidence);
}

}  // namespace segnav::models::rl
