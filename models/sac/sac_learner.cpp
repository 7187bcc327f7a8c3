// The SAC learner (sac_distributed.h): a thread per client fills the replay from its link (or
// collects its evaluation reports); the main thread updates, pushes parameter versions and makes
// the hooks' calls.
#include <atomic>
#include <cstdio>
#include <deque>
#include <filesystem>
#include <fstream>
#include <map>
#include <mutex>
#include <optional>
#include <thread>

#include "models/core/checkpoint.h"
#include "models/core/torch_runtime.h"
#include "models/rl/data_parallel.h"
#include "models/sac/sac_distributed.h"
#include "models/sac/sac_protocol.h"
#include "models/sac/sac_replay.h"
#include "sims/core/atomic_file.h"
#include "sims/core/check.h"

namespace segnav::models::sac {

nlohmann::json ClientStats::to_json() const {
  return {{"id", id},         {"role", client_role_name(role)}, {"pid", pid},
          {"messages", messages}, {"transitions", transitions}, {"episodes", episodes},
          {"duplicates", duplicates}, {"gaps", gaps},       {"last_version_pushed", last_version_pushed},
          {"alive", alive},   {"said_goodbye", said_goodbye}, {"lost", lost}};
}

nlohmann::json SacProgress::to_json() const {
  nlohmann::json workers = nlohmann::json::object();
  for (const auto& [id, rate] : worker_steps_per_s) workers[std::to_string(id)] = rate;
  return {{"updates", updates},
          {"total_updates", total_updates},
          {"env_steps", env_steps},
          {"version", version},
          {"elapsed_s", elapsed_s},
          {"eta_s", eta_s},
          {"updates_per_s", updates_per_s},
          {"env_steps_per_s", env_steps_per_s},
          {"worker_steps_per_s", workers},
          {"return", train_return},
          {"success", train_success},
          {"spl", train_spl},
          {"episodes", train_episodes},
          {"eval_success", eval_success},
          {"eval_spl", eval_spl},
          {"eval_episodes", eval_episodes},
          {"critic_loss", last.critic_loss},
          {"actor_loss", last.actor_loss},
          {"alpha_loss", last.alpha_loss},
          {"alpha", last.alpha},
          {"entropy", last.entropy},
          {"q", last.q},
          {"transport_fraction", transport_fraction},
          {"replay_fill", replay_fill},
          {"learning_s", learning_s},
          {"learning_env_steps", learning_env_steps},
          {"workers_alive", workers_alive},
          {"evaluators_alive", evaluators_alive},
          {"phase", phase}};
}

nlohmann::json LearnerResult::to_json() const {
  nlohmann::json c = nlohmann::json::array();
  for (const auto& s : clients) c.push_back(s.to_json());
  return {{"last", last.to_json()}, {"checkpoint", checkpoint}, {"seconds", seconds}, {"clients", c}};
}

std::string snapshot_file(long long updates) {
  char name[64];
  std::snprintf(name, sizeof name, "snapshots/update_%07lld.pt", updates);
  return name;
}

namespace {

constexpr std::size_t kWindow = 100;  // episodes in the training / evaluation means

struct Slot {
  ClientStats stats;               // guarded by the learner's mutex
  std::unique_ptr<PairLink> link;  // set by the slot's thread before `ready`
  std::atomic<bool> ready{false}, finished{false}, goodbye{false};
  std::mutex send_mutex;           // the link's one send at a time: parameter pushes and the farewell
  std::thread thread;
};

// The config a learner runs: the one given, else the resumed checkpoint's; validated. The torch
// seed is set here, before the networks are made.
SacConfig learner_config(const LearnerOptions& options) {
  SacConfig config = options.config;
  if (!options.config_given) {
    SEGNAV_CHECK(!options.resume.empty(), "train sac: give --config FILE (or --resume CKPT)");
    config = SacConfig::from_json(read_checkpoint_meta(options.resume, "sac").config);
  }
  config.validate();
  torch::manual_seed(config.train.seed);
  return config;
}

class Learner {
 public:
  Learner(const LearnerOptions& options, const LearnerHooks& hooks);
  LearnerResult run();

 private:
  void restore_replay_and_optimizers();
  // Each client's thread.
  void accept_clients();
  void serve(Slot& slot);
  void serve_worker(Slot& slot);
  void serve_evaluator(Slot& slot);
  // The main thread.
  void train();
  void post(std::function<void()> event);
  void log(const std::string& line);
  void dispatch();
  void new_version();
  void push();
  SacProgress make_progress(const std::string& phase);
  std::string save(const std::string& file, bool snapshot = false);
  void save_resume_state();
  bool should_stop() const { return hooks_.should_stop && hooks_.should_stop(); }
  void check_workers();

  const LearnerOptions& options_;
  const LearnerHooks& hooks_;
  const Clock::time_point start_ = Clock::now();
  const SacConfig config_;
  const SacTrainConfig& tc_ = config_.train;
  SacLearner learner_;
  long long env_steps_before_ = 0;
  long long total_updates_ = 0;
  ReplayBuffer replay_;
  const TransitionCodec codec_;
  torch::Tensor farewell_;
  std::optional<ControlStore> store_;

  std::mutex mutex_;  // slots' stats, windows, events
  std::vector<std::unique_ptr<Slot>> slots_;
  std::deque<TransitionRecord> train_window_;
  std::deque<EvaluationReport> eval_window_;
  std::deque<std::function<void()>> events_;  // hook calls, made on the main thread
  std::atomic<bool> stopping_{false};
  std::atomic<std::int64_t> frame_client_{0};
  std::atomic<long long> transitions_{0};

  // Parameters: a version per push, sent to every live client that has not got it.
  std::int64_t version_ = 0;
  torch::Tensor parameters_message_;

  SacProgress progress_;
  double transport_s_ = 0, learning_start_s_ = -1, last_progress_s_ = 0;
  long long learning_start_steps_ = 0, last_progress_steps_ = 0, last_progress_updates_ = 0;
  std::map<std::int64_t, long long> last_worker_transitions_;
  long long last_reported_ = -1;  // the update of the last "learning" report
};

Learner::Learner(const LearnerOptions& options, const LearnerHooks& hooks)
    : options_(options),
      hooks_(hooks),
      config_(learner_config(options)),
      learner_(config_, parse_device(options.device)),
      replay_(config_.sac.replay_capacity, config_.sac.replay_memory_mb, config_.sac.batch_size,
              config_.model.frame_stack, config_.task.camera.height, config_.task.camera.width, config_.sensor_size(),
              config_.train.seed),
      codec_(config_) {
  if (!options.resume.empty()) {
    const auto meta = load_checkpoint(options.resume, "sac", *learner_.model(), nullptr);
    learner_.set_updates(meta.updates);
    env_steps_before_ = meta.step;
  }
  total_updates_ = options.max_updates > 0 ? std::min(tc_.updates, learner_.updates() + options.max_updates)
                                           : tc_.updates;
  last_progress_updates_ = learner_.updates();
  progress_.total_updates = total_updates_;
  std::filesystem::create_directories(options.out_dir);
  if (!options.resume.empty()) restore_replay_and_optimizers();
  // Every parameter message has the one size clients post their receives with.
  farewell_ = encode_parameters(kFarewell, torch::zeros({parameter_count(learner_.model()->acting_parameters())}));

  const int port = options.master_port > 0 ? options.master_port : rl::free_loopback_port();
  store_.emplace(ControlStore::serve(options.master_addr, port, tc_.timeout_s));
  store_->set("sac/config", config_.to_json().dump());
  store_->set(kLearnerAddressKey, options.master_addr);
  store_->add(kClientsKey, 0);
  if (hooks.on_listening) hooks.on_listening(port);
}

// A run stopped before its end (a preemption, a stop) left its replay and optimisers beside its
// latest.pt: continue with them, not with an empty replay and fresh optimisers.
void Learner::restore_replay_and_optimizers() {
  const auto dir = std::filesystem::path(options_.resume).parent_path();
  std::ifstream in(dir / kResumeStateFile);
  const auto state = in ? nlohmann::json::parse(in, nullptr, false) : nlohmann::json();
  if (state.is_object() && state.value("updates", -1LL) == learner_.updates()) {
    learner_.load_optimizers((dir / state.value("optimizers", std::string())).string());
    replay_.load((dir / state.value("replay", std::string())).string());
    if (hooks_.on_log)
      hooks_.on_log("resumed with the replay (" + std::to_string(replay_.size()) +
                    " steps) and optimiser state saved at update " + std::to_string(learner_.updates()));
  } else if (hooks_.on_log) {
    hooks_.on_log("no resume state for update " + std::to_string(learner_.updates()) + " beside " + options_.resume +
                  ": the replay starts empty and the optimisers fresh");
  }
}

void Learner::post(std::function<void()> event) {
  std::lock_guard lock(mutex_);
  events_.push_back(std::move(event));
}

void Learner::log(const std::string& line) {
  if (hooks_.on_log) post([this, line] { hooks_.on_log(line); });
}

void Learner::dispatch() {
  std::deque<std::function<void()>> due;
  {
    std::lock_guard lock(mutex_);
    due.swap(events_);
  }
  for (auto& e : due) e();
}

void Learner::accept_clients() {
  std::int64_t known = 0;
  while (!stopping_) {
    std::int64_t joined = 0;
    try {
      joined = store_->add(kClientsKey, 0);
    } catch (const std::exception&) {
    }
    while (known < joined) {
      auto slot = std::make_unique<Slot>();
      slot->stats.id = ++known;
      Slot& s = *slot;
      {
        std::lock_guard lock(mutex_);
        slots_.push_back(std::move(slot));
      }
      s.thread = std::thread([this, &s] { serve(s); });
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
  }
}

void Learner::serve(Slot& slot) {
  const std::int64_t id = slot.stats.id;
  std::string name;
  try {
    const std::string role = store_->get(client_key(id) + "/role");
    const std::string pid = store_->get(client_key(id) + "/pid");
    {
      std::lock_guard lock(mutex_);
      slot.stats.role = role == "evaluator" ? ClientRole::kEvaluator : ClientRole::kWorker;
      slot.stats.pid = std::stoll(pid);
      name = role_and_id(slot.stats.role, id);
    }
    slot.link = std::make_unique<PairLink>(*store_, id, true);
    {
      std::lock_guard lock(mutex_);
      slot.stats.alive = true;
    }
    slot.ready = true;
    log(name + " joined (pid " + pid + ")");
    if (slot.stats.role == ClientRole::kWorker) serve_worker(slot);
    else serve_evaluator(slot);
    // The goodbye: answer it with the farewell version, so that the client's posted receive is
    // matched before it leaves.
    slot.goodbye = true;
    {
      std::lock_guard send_lock(slot.send_mutex);
      slot.link->send(farewell_, kTagParameters);
    }
    std::lock_guard lock(mutex_);
    slot.stats.said_goodbye = true;
    slot.stats.alive = false;
    events_.push_back([this, name] {
      if (hooks_.on_log) hooks_.on_log(name + " left");
    });
  } catch (const std::exception& e) {
    std::lock_guard lock(mutex_);
    slot.stats.alive = false;
    slot.stats.lost = e.what();
    if (frame_client_ == id) frame_client_ = 0;
    const std::string line = (name.empty() ? "client " + std::to_string(id) : name) + " lost: " + e.what();
    if (hooks_.on_log) events_.push_back([this, line] { hooks_.on_log(line); });
  }
  slot.finished = true;
}

// A rollout worker's chunks into the replay until its goodbye; a chunk seen before is dropped, a
// skipped sequence number counted.
void Learner::serve_worker(Slot& slot) {
  const std::int64_t id = slot.stats.id;
  auto message = codec_.empty_message();
  auto last_frame = Clock::now() - std::chrono::seconds(1);
  while (true) {
    slot.link->recv(message, kTagTransitions, tc_.timeout_s);
    auto chunk = codec_.decode(message);
    if (chunk.sequence == kGoodbye) return;
    {
      std::lock_guard lock(mutex_);
      const std::int64_t expected = slot.stats.messages + slot.stats.duplicates + slot.stats.gaps;
      if (chunk.sequence < expected) {
        ++slot.stats.duplicates;
        continue;
      }
      slot.stats.gaps += chunk.sequence - expected;
      ++slot.stats.messages;
      slot.stats.transitions += static_cast<long long>(chunk.records.size());
    }
    for (const auto& r : chunk.records) {
      ReplayStep step;
      step.frame = r.frame.data();
      step.sensors = r.sensors.data();
      step.action[0] = r.action[0];
      step.action[1] = r.action[1];
      step.reward = r.reward;
      step.episode_start = r.episode_start;
      step.episode_end = r.episode_end;
      replay_.add(id * kStreamsPerClient + r.env, step);
      if (r.episode_end) {
        std::lock_guard lock(mutex_);
        ++slot.stats.episodes;
        train_window_.push_back(r);
        if (train_window_.size() > kWindow) train_window_.pop_front();
        if (hooks_.on_episode) {
          auto copy = r;
          copy.frame.clear();
          events_.push_back([this, copy, id] { hooks_.on_episode(copy, id); });
        }
      }
    }
    transitions_ += static_cast<long long>(chunk.records.size());
    std::int64_t no_client = 0;
    frame_client_.compare_exchange_strong(no_client, id);
    if (hooks_.on_frame && frame_client_ == id && seconds_since(last_frame) >= 0.2) {
      last_frame = Clock::now();
      for (const auto& r : chunk.records)
        if (r.env == 0) {
          post([this, frame = r.frame, h = config_.task.camera.height, w = config_.task.camera.width] {
            hooks_.on_frame(frame, h, w);
          });
          break;
        }
    }
  }
}

void Learner::serve_evaluator(Slot& slot) {
  auto message = EvaluationReport::empty_message();
  while (true) {
    slot.link->recv(message, kTagEvaluation, tc_.timeout_s);
    const auto report = EvaluationReport::decode(message);
    if (report.episode == kGoodbye) return;
    std::lock_guard lock(mutex_);
    ++slot.stats.messages;
    ++slot.stats.episodes;
    eval_window_.push_back(report);
    if (eval_window_.size() > kWindow) eval_window_.pop_front();
    if (hooks_.on_evaluation) events_.push_back([this, report] { hooks_.on_evaluation(report); });
  }
}

void Learner::new_version() {
  parameters_message_ = encode_parameters(++version_, flatten_parameters(learner_.model()->acting_parameters()));
}

// Clients keep a receive posted on a thread of their own, so a send completes as fast as the
// link carries it.
void Learner::push() {
  std::vector<Slot*> live;
  {
    std::lock_guard lock(mutex_);
    for (auto& s : slots_)
      if (s->ready && !s->goodbye && s->stats.alive && s->stats.last_version_pushed < version_) live.push_back(s.get());
  }
  for (Slot* s : live) {
    std::lock_guard send_lock(s->send_mutex);
    if (s->goodbye) continue;
    try {
      s->link->send(parameters_message_, kTagParameters);
      std::lock_guard lock(mutex_);
      s->stats.last_version_pushed = version_;
    } catch (const std::exception& e) {
      log("client " + std::to_string(s->stats.id) + ": parameter push failed: " + e.what());
    }
  }
}

SacProgress Learner::make_progress(const std::string& phase) {
  const double now = seconds_since(start_);
  const double dt = std::max(1e-6, now - last_progress_s_);
  SacProgress p = progress_;
  p.phase = phase;
  p.updates = learner_.updates();
  p.env_steps = env_steps_before_ + transitions_;
  p.version = version_;
  p.elapsed_s = now;
  p.updates_per_s = static_cast<double>(p.updates - last_progress_updates_) / dt;
  p.env_steps_per_s = static_cast<double>(transitions_ - last_progress_steps_) / dt;
  p.eta_s = p.updates_per_s > 0 ? static_cast<double>(total_updates_ - p.updates) / p.updates_per_s : 0;
  p.transport_fraction = learning_start_s_ >= 0 ? transport_s_ / std::max(1e-6, now - learning_start_s_) : 0;
  p.replay_fill = static_cast<double>(replay_.size()) / replay_.capacity();
  p.learning_s = learning_start_s_ >= 0 ? now - learning_start_s_ : 0;
  p.learning_env_steps = learning_start_s_ >= 0 ? transitions_ - learning_start_steps_ : 0;
  {
    std::lock_guard lock(mutex_);
    p.worker_steps_per_s.clear();
    p.workers_alive = p.evaluators_alive = 0;
    for (const auto& s : slots_) {
      if (!s->stats.alive) continue;
      if (s->stats.role == ClientRole::kWorker) {
        ++p.workers_alive;
        p.worker_steps_per_s.push_back(
            {s->stats.id, static_cast<double>(s->stats.transitions - last_worker_transitions_[s->stats.id]) / dt});
      } else {
        ++p.evaluators_alive;
      }
      last_worker_transitions_[s->stats.id] = s->stats.transitions;
    }
    p.train_episodes = static_cast<int>(train_window_.size());
    p.train_return = p.train_success = p.train_spl = 0;
    for (const auto& r : train_window_) {
      p.train_return += r.episode_return / p.train_episodes;
      p.train_success += r.success / p.train_episodes;
      p.train_spl += r.spl / p.train_episodes;
    }
    p.eval_episodes = static_cast<int>(eval_window_.size());
    p.eval_success = p.eval_spl = 0;
    for (const auto& r : eval_window_) {
      p.eval_success += r.success / p.eval_episodes;
      p.eval_spl += r.spl / p.eval_episodes;
    }
  }
  last_progress_s_ = now;
  last_progress_steps_ = transitions_;
  last_progress_updates_ = p.updates;
  progress_ = p;
  return p;
}

std::string Learner::save(const std::string& file, bool snapshot) {
  CheckpointMeta meta;
  meta.model = "sac";
  meta.step = env_steps_before_ + transitions_;
  meta.updates = learner_.updates();
  meta.config = config_.to_json();
  meta.metrics = progress_.to_json();
  const auto path = std::filesystem::path(options_.out_dir) / file;
  if (snapshot) std::filesystem::create_directories(path.parent_path());
  save_checkpoint(path.string(), meta, *learner_.model(), nullptr);
  if (hooks_.on_checkpoint && !snapshot) hooks_.on_checkpoint(path.string(), progress_);
  return path.string();
}

// Stopped before the end: what a resumed run needs besides the parameters.
void Learner::save_resume_state() {
  const auto dir = std::filesystem::path(options_.out_dir);
  learner_.save_optimizers((dir / "resume_optimizers.pt").string());
  replay_.save((dir / "resume_replay.bin").string());
  write_file_atomically((dir / kResumeStateFile).string(),
                        nlohmann::json{{"updates", learner_.updates()}, {"optimizers", "resume_optimizers.pt"},
                                       {"replay", "resume_replay.bin"}, {"replay_steps", replay_.size()}}
                            .dump(2));
  if (hooks_.on_log)
    hooks_.on_log("saved the resume state at update " + std::to_string(learner_.updates()) + ": replay of " +
                  std::to_string(replay_.size()) + " steps and the optimisers");
}

// A learner without rollout workers would train on a frozen replay, or wait for its warm-up
// forever: once every worker that joined is gone, or when none has joined within the link
// timeout, it stops with an error naming them.
void Learner::check_workers() {
  std::lock_guard lock(mutex_);
  int joined = 0, alive = 0;
  std::string gone;
  for (const auto& s : slots_) {
    if (!s->ready || s->stats.role != ClientRole::kWorker) continue;
    ++joined;
    if (s->stats.alive) {
      ++alive;
      continue;
    }
    gone += (gone.empty() ? "" : "; ") + role_and_id(ClientRole::kWorker, s->stats.id) + " (pid " +
            std::to_string(s->stats.pid) + ")" + (s->stats.lost.empty() ? " left" : " lost: " + s->stats.lost);
  }
  if (joined > 0 && alive == 0)
    throw Error("every rollout worker is gone (" + gone + "); the learner stops rather than train on a replay nobody fills");
  if (joined == 0 && seconds_since(start_) > tc_.timeout_s)
    throw Error("no rollout worker joined within " + std::to_string(static_cast<int>(tc_.timeout_s)) +
                " s (train.timeout_s): give --workers N, or start workers with `segnav train sac --role worker "
                "--master-addr A --master-port P`");
}

// The warm-up (the workers fill the replay with the initial policy), then the updates.
void Learner::train() {
  new_version();
  auto last_report = Clock::now();
  while (replay_.added() < config_.sac.learning_starts && !should_stop()) {
    push();
    dispatch();
    check_workers();
    if (seconds_since(last_report) >= 1.0) {
      last_report = Clock::now();
      if (hooks_.on_progress) hooks_.on_progress(make_progress("warm-up"));
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  learning_start_s_ = seconds_since(start_);
  learning_start_steps_ = transitions_;
  while (learner_.updates() < total_updates_ && !should_stop() &&
         (tc_.max_env_steps <= 0 || env_steps_before_ + transitions_ < tc_.max_env_steps)) {
    const auto batch = replay_.sample(config_.sac.batch_size);
    progress_.last = learner_.update(batch);
    const auto t0 = Clock::now();
    if (learner_.updates() % tc_.push_every == 0) new_version();
    push();
    transport_s_ += seconds_since(t0);
    dispatch();
    if (learner_.updates() % tc_.log_every == 0) {
      check_workers();
      if (hooks_.on_progress) hooks_.on_progress(make_progress("learning"));
      last_reported_ = learner_.updates();
    }
    if (learner_.updates() % tc_.checkpoint_every == 0) save("latest.pt");
    if (tc_.snapshot_every > 0 && learner_.updates() % tc_.snapshot_every == 0) save(snapshot_file(learner_.updates()), true);
  }
}

LearnerResult Learner::run() {
  std::thread accept([this] { accept_clients(); });
  std::exception_ptr failure;
  try {
    train();
  } catch (...) {
    failure = std::current_exception();
  }
  // Stop: raise the flag, let every client say goodbye (or time out), then close.
  try {
    store_->set(kStopKey, "1");
  } catch (const std::exception&) {
  }
  stopping_ = true;
  accept.join();
  for (auto& s : slots_)
    if (s->thread.joinable()) s->thread.join();
  dispatch();
  if (failure) std::rethrow_exception(failure);
  make_progress("done");
  LearnerResult result;
  result.checkpoint = save("latest.pt");
  if (should_stop() && learner_.updates() < total_updates_) save_resume_state();
  // The last report, unless the loop just made it at this update (a curve has each update once).
  if (hooks_.on_progress && learner_.updates() != last_reported_) hooks_.on_progress(progress_);
  result.last = progress_;
  result.seconds = seconds_since(start_);
  for (const auto& s : slots_) result.clients.push_back(s->stats);
  return result;
}

}  // namespace

LearnerResult run_learner(const LearnerOptions& options, const LearnerHooks& hooks) {
  return Learner(options, hooks).run();
}

}  // namespace segnav::models::sac
