#include "models/sac/sac_distributed.h"

#include <unistd.h>

#include <atomic>
#include <chrono>
#include <condition_variable>
#include <cstdio>
#include <deque>
#include <filesystem>
#include <fstream>
#include <mutex>
#include <thread>

#include "models/core/torch_runtime.h"
#include "models/rl/checkpoint.h"
#include "models/rl/data_parallel.h"
#include "models/sac/sac_evaluation.h"
#include "models/sac/sac_observation.h"
#include "models/sac/sac_replay.h"
#include "sims/core/check.h"
#include "sims/env/scene_library.h"

namespace segnav::models::sac {

namespace {

using Clock = std::chrono::steady_clock;
double since(Clock::time_point t) { return std::chrono::duration<double>(Clock::now() - t).count(); }

constexpr const char* kStopKey = "sac/stop";
constexpr const char* kClientsKey = "sac/clients";
constexpr std::int64_t kGoodbye = -1;   // a transition chunk's sequence / a report's episode
constexpr std::int64_t kFarewell = -1;  // the parameter version answering a goodbye
constexpr std::size_t kWindow = 100;    // episodes in the training / evaluation means
constexpr std::int64_t kStreamsPerClient = 1 << 16;

std::string client_key(std::int64_t id) { return "sac/client/" + std::to_string(id); }

std::string role_and_id(ClientRole role, std::int64_t id) { return std::string(client_role_name(role)) + " " + std::to_string(id); }

}  // namespace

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

nlohmann::json ClientResult::to_json() const {
  return {{"id", id}, {"messages", messages}, {"transitions", transitions}, {"episodes", episodes},
          {"versions_received", versions.size()}, {"first_version", versions.empty() ? 0 : versions.front()},
          {"last_version", versions.empty() ? 0 : versions.back()}, {"ended", ended}};
}

// ---------------------------------------------------------------------------------------------
// Learner

namespace {

struct Slot {
  ClientStats stats;               // guarded by the learner's mutex
  std::unique_ptr<PairLink> link;  // set by the slot's thread before `ready`
  std::atomic<bool> ready{false}, finished{false}, goodbye{false};
  std::mutex send_mutex;           // the link's one send at a time: parameter pushes and the farewell
  std::thread thread;
};

struct Windows {
  std::deque<TransitionRecord> train;
  std::deque<EvaluationReport> eval;
};

}  // namespace

std::string snapshot_file(long long updates) {
  char name[64];
  std::snprintf(name, sizeof name, "snapshots/update_%07lld.pt", updates);
  return name;
}

LearnerResult run_learner(const LearnerOptions& options, const LearnerHooks& hooks) {
  const auto start = Clock::now();
  SacConfig config = options.config;
  if (!options.config_given) {
    SEGNAV_CHECK(!options.resume.empty(), "train sac: give --config FILE (or --resume CKPT)");
    config = SacConfig::from_json(rl::read_checkpoint_meta(options.resume, "sac").config);
  }
  config.validate();
  const auto& tc = config.train;
  const torch::Device device = parse_device(options.device);
  torch::manual_seed(tc.seed);
  SacLearner learner(config, device);
  long long env_steps_before = 0;
  if (!options.resume.empty()) {
    const auto meta = rl::load_checkpoint(options.resume, "sac", *learner.model(), nullptr);
    learner.set_updates(meta.updates);
    env_steps_before = meta.step;
  }
  const long long total_updates = options.max_updates > 0 ? std::min(tc.updates, learner.updates() + options.max_updates)
                                                          : tc.updates;
  ReplayBuffer replay(config.sac.replay_capacity, config.sac.replay_memory_mb, config.sac.batch_size,
                      config.model.frame_stack, config.task.camera.height, config.task.camera.width,
                      config.sensor_size(), tc.seed);
  const TransitionCodec codec(config);
  std::filesystem::create_directories(options.out_dir);
  // A run stopped before its end (a preemption, a stop) left its replay and optimisers beside its
  // latest.pt: continue with them, not with an empty replay and fresh optimisers.
  if (!options.resume.empty()) {
    const auto dir = std::filesystem::path(options.resume).parent_path();
    std::ifstream in(dir / kResumeStateFile);
    const auto state = in ? nlohmann::json::parse(in, nullptr, false) : nlohmann::json();
    if (state.is_object() && state.value("updates", -1LL) == learner.updates()) {
      learner.load_optimizers((dir / state.value("optimizers", std::string())).string());
      replay.load((dir / state.value("replay", std::string())).string());
      if (hooks.on_log)
        hooks.on_log("resumed with the replay (" + std::to_string(replay.size()) + " steps) and optimiser state saved at update " +
                     std::to_string(learner.updates()));
    } else if (hooks.on_log) {
      hooks.on_log("no resume state for update " + std::to_string(learner.updates()) + " beside " + options.resume +
                   ": the replay starts empty and the optimisers fresh");
    }
  }
  // Every parameter message has the one size clients post their receives with.
  const auto farewell = encode_parameters(kFarewell, torch::zeros({parameter_count(learner.model()->acting_parameters())}));

  const int port = options.master_port > 0 ? options.master_port : rl::free_loopback_port();
  auto store = ControlStore::serve(options.master_addr, port, tc.timeout_s);
  store.set("sac/config", config.to_json().dump());
  store.set(kLearnerAddressKey, options.master_addr);
  store.add(kClientsKey, 0);
  if (hooks.on_listening) hooks.on_listening(port);

  std::mutex mutex;  // slots' stats, windows, events
  std::vector<std::unique_ptr<Slot>> slots;
  Windows windows;
  std::deque<std::function<void()>> events;  // hook calls, made on the main thread
  std::atomic<bool> stopping{false};
  std::atomic<std::int64_t> frame_client{0};
  std::atomic<long long> transitions{0};
  auto post = [&](std::function<void()> e) {
    std::lock_guard lock(mutex);
    events.push_back(std::move(e));
  };
  auto log = [&](const std::string& line) {
    if (hooks.on_log) post([&hooks, line] { hooks.on_log(line); });
  };

  auto serve_slot = [&](Slot& slot) {
    const std::int64_t id = slot.stats.id;
    std::string name;
    try {
      const std::string role = store.get(client_key(id) + "/role");
      const std::string pid = store.get(client_key(id) + "/pid");
      {
        std::lock_guard lock(mutex);
        slot.stats.role = role == "evaluator" ? ClientRole::kEvaluator : ClientRole::kWorker;
        slot.stats.pid = std::stoll(pid);
        name = role_and_id(slot.stats.role, id);
      }
      slot.link = std::make_unique<PairLink>(store, id, true);
      {
        std::lock_guard lock(mutex);
        slot.stats.alive = true;
      }
      slot.ready = true;
      log(name + " joined (pid " + pid + ")");
      if (slot.stats.role == ClientRole::kWorker) {
        auto message = codec.empty_message();
        auto last_frame = Clock::now() - std::chrono::seconds(1);
        while (true) {
          slot.link->recv(message, kTagTransitions, tc.timeout_s);
          auto chunk = codec.decode(message);
          if (chunk.sequence == kGoodbye) break;
          std::int64_t expected;
          {
            std::lock_guard lock(mutex);
            expected = slot.stats.messages + slot.stats.duplicates + slot.stats.gaps;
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
            replay.add(id * kStreamsPerClient + r.env, step);
            if (r.episode_end) {
              std::lock_guard lock(mutex);
              ++slot.stats.episodes;
              windows.train.push_back(r);
              if (windows.train.size() > kWindow) windows.train.pop_front();
              if (hooks.on_episode) {
                auto copy = r;
                copy.frame.clear();
                events.push_back([&hooks, copy, id] { hooks.on_episode(copy, id); });
              }
            }
          }
          transitions += static_cast<long long>(chunk.records.size());
          std::int64_t expected_client = 0;
          frame_client.compare_exchange_strong(expected_client, id);
          if (hooks.on_frame && frame_client == id && since(last_frame) >= 0.2) {
            last_frame = Clock::now();
            for (const auto& r : chunk.records)
              if (r.env == 0) {
                post([&hooks, frame = r.frame, h = config.task.camera.height, w = config.task.camera.width] {
                  hooks.on_frame(frame, h, w);
                });
                break;
              }
          }
        }
      } else {
        auto message = EvaluationReport::empty_message();
        while (true) {
          slot.link->recv(message, kTagEvaluation, tc.timeout_s);
          const auto report = EvaluationReport::decode(message);
          if (report.episode == kGoodbye) break;
          std::lock_guard lock(mutex);
          ++slot.stats.messages;
          ++slot.stats.episodes;
          windows.eval.push_back(report);
          if (windows.eval.size() > kWindow) windows.eval.pop_front();
          if (hooks.on_evaluation) events.push_back([&hooks, report] { hooks.on_evaluation(report); });
        }
      }
      // The goodbye: answer it with the farewell version, so that the client's posted receive is
      // matched before it leaves.
      slot.goodbye = true;
      {
        std::lock_guard send_lock(slot.send_mutex);
        slot.link->send(farewell, kTagParameters);
      }
      std::lock_guard lock(mutex);
      slot.stats.said_goodbye = true;
      slot.stats.alive = false;
      events.push_back([&hooks, name] {
        if (hooks.on_log) hooks.on_log(name + " left");
      });
    } catch (const std::exception& e) {
      std::lock_guard lock(mutex);
      slot.stats.alive = false;
      slot.stats.lost = e.what();
      if (frame_client == id) frame_client = 0;
      const std::string line = (name.empty() ? "client " + std::to_string(id) : name) + " lost: " + e.what();
      if (hooks.on_log) events.push_back([&hooks, line] { hooks.on_log(line); });
    }
    slot.finished = true;
  };

  std::thread accept([&] {
    std::int64_t known = 0;
    while (!stopping) {
      std::int64_t joined = 0;
      try {
        joined = store.add(kClientsKey, 0);
      } catch (const std::exception&) {
      }
      while (known < joined) {
        auto slot = std::make_unique<Slot>();
        slot->stats.id = ++known;
        Slot& s = *slot;
        {
          std::lock_guard lock(mutex);
          slots.push_back(std::move(slot));
        }
        s.thread = std::thread([&serve_slot, &s] { serve_slot(s); });
      }
      std::this_thread::sleep_for(std::chrono::milliseconds(50));
    }
  });

  // Parameters: a version per push, sent to every live client that has not got it (clients keep a
  // receive posted on a thread of their own, so a send completes as fast as the link carries it).
  std::int64_t version = 0;
  torch::Tensor parameters_message;
  auto new_version = [&] {
    parameters_message = encode_parameters(++version, flatten_parameters(learner.model()->acting_parameters()));
  };
  auto push = [&] {
    std::vector<Slot*> live;
    {
      std::lock_guard lock(mutex);
      for (auto& s : slots)
        if (s->ready && !s->goodbye && s->stats.alive && s->stats.last_version_pushed < version) live.push_back(s.get());
    }
    for (Slot* s : live) {
      std::lock_guard send_lock(s->send_mutex);
      if (s->goodbye) continue;
      try {
        s->link->send(parameters_message, kTagParameters);
        std::lock_guard lock(mutex);
        s->stats.last_version_pushed = version;
      } catch (const std::exception& e) {
        log("client " + std::to_string(s->stats.id) + ": parameter push failed: " + e.what());
      }
    }
  };
  auto dispatch = [&] {
    std::deque<std::function<void()>> due;
    {
      std::lock_guard lock(mutex);
      due.swap(events);
    }
    for (auto& e : due) e();
  };

  SacProgress progress;
  progress.total_updates = total_updates;
  double transport_s = 0, learning_start_s = -1, last_progress_s = 0;
  long long learning_start_steps = 0;
  long long last_progress_steps = 0, last_progress_updates = learner.updates();
  std::map<std::int64_t, long long> last_worker_transitions;
  auto make_progress = [&](const std::string& phase) {
    const double now = since(start);
    const double dt = std::max(1e-6, now - last_progress_s);
    SacProgress p = progress;
    p.phase = phase;
    p.updates = learner.updates();
    p.env_steps = env_steps_before + transitions;
    p.version = version;
    p.elapsed_s = now;
    p.updates_per_s = static_cast<double>(p.updates - last_progress_updates) / dt;
    p.env_steps_per_s = static_cast<double>(transitions - last_progress_steps) / dt;
    p.eta_s = p.updates_per_s > 0 ? static_cast<double>(total_updates - p.updates) / p.updates_per_s : 0;
    p.transport_fraction = learning_start_s >= 0 ? transport_s / std::max(1e-6, now - learning_start_s) : 0;
    p.replay_fill = static_cast<double>(replay.size()) / replay.capacity();
    p.learning_s = learning_start_s >= 0 ? now - learning_start_s : 0;
    p.learning_env_steps = learning_start_s >= 0 ? transitions - learning_start_steps : 0;
    {
      std::lock_guard lock(mutex);
      p.worker_steps_per_s.clear();
      p.workers_alive = p.evaluators_alive = 0;
      for (const auto& s : slots) {
        if (!s->stats.alive) continue;
        if (s->stats.role == ClientRole::kWorker) {
          ++p.workers_alive;
          p.worker_steps_per_s.push_back(
              {s->stats.id, static_cast<double>(s->stats.transitions - last_worker_transitions[s->stats.id]) / dt});
        } else {
          ++p.evaluators_alive;
        }
        last_worker_transitions[s->stats.id] = s->stats.transitions;
      }
      p.train_episodes = static_cast<int>(windows.train.size());
      p.train_return = p.train_success = p.train_spl = 0;
      for (const auto& r : windows.train) {
        p.train_return += r.episode_return / p.train_episodes;
        p.train_success += r.success / p.train_episodes;
        p.train_spl += r.spl / p.train_episodes;
      }
      p.eval_episodes = static_cast<int>(windows.eval.size());
      p.eval_success = p.eval_spl = 0;
      for (const auto& r : windows.eval) {
        p.eval_success += r.success / p.eval_episodes;
        p.eval_spl += r.spl / p.eval_episodes;
      }
    }
    last_progress_s = now;
    last_progress_steps = transitions;
    last_progress_updates = p.updates;
    progress = p;
    return p;
  };
  auto save = [&](const std::string& file, bool snapshot = false) {
    rl::CheckpointMeta meta;
    meta.model = "sac";
    meta.step = env_steps_before + transitions;
    meta.updates = learner.updates();
    meta.config = config.to_json();
    meta.metrics = progress.to_json();
    const auto path = std::filesystem::path(options.out_dir) / file;
    if (snapshot) std::filesystem::create_directories(path.parent_path());
    rl::save_checkpoint(path.string(), meta, *learner.model(), nullptr);
    if (hooks.on_checkpoint && !snapshot) hooks.on_checkpoint(path.string(), progress);
    return path.string();
  };
  auto should_stop = [&] { return hooks.should_stop && hooks.should_stop(); };
  // A learner without rollout workers would train on a frozen replay, or wait for its warm-up
  // forever: once every worker that joined is gone, or when none has joined within the link
  // timeout, it stops with an error naming them.
  auto check_workers = [&] {
    std::lock_guard lock(mutex);
    int joined = 0, alive = 0;
    std::string gone;
    for (const auto& s : slots) {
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
    if (joined == 0 && since(start) > tc.timeout_s)
      throw Error("no rollout worker joined within " + std::to_string(static_cast<int>(tc.timeout_s)) +
                  " s (train.timeout_s): give --workers N, or start workers with `segnav train sac --role worker "
                  "--master-addr A --master-port P`");
  };

  std::string checkpoint;
  std::exception_ptr failure;
  long long last_reported = -1;  // the update of the last "learning" report
  try {
    new_version();
    // Warm-up: the workers fill the replay with the initial policy.
    auto last_report = Clock::now();
    while (replay.added() < config.sac.learning_starts && !should_stop()) {
      push();
      dispatch();
      check_workers();
      if (since(last_report) >= 1.0) {
        last_report = Clock::now();
        if (hooks.on_progress) hooks.on_progress(make_progress("warm-up"));
      }
      std::this_thread::sleep_for(std::chrono::milliseconds(20));
    }
    learning_start_s = since(start);
    learning_start_steps = transitions;
    while (learner.updates() < total_updates && !should_stop() &&
           (tc.max_env_steps <= 0 || env_steps_before + transitions < tc.max_env_steps)) {
      const auto batch = replay.sample(config.sac.batch_size);
      progress.last = learner.update(batch);
      const auto t0 = Clock::now();
      if (learner.updates() % tc.push_every == 0) new_version();
      push();
      transport_s += since(t0);
      dispatch();
      if (learner.updates() % tc.log_every == 0) {
        check_workers();
        if (hooks.on_progress) hooks.on_progress(make_progress("learning"));
        last_reported = learner.updates();
      }
      if (learner.updates() % tc.checkpoint_every == 0) save("latest.pt");
      if (tc.snapshot_every > 0 && learner.updates() % tc.snapshot_every == 0) {
        save(snapshot_file(learner.updates()), true);
      }
    }
  } catch (...) {
    failure = std::current_exception();
  }
  // Stop: raise the flag, let every client say goodbye (or time out), then close.
  try {
    store.set(kStopKey, "1");
  } catch (const std::exception&) {
  }
  stopping = true;
  accept.join();
  for (auto& s : slots)
    if (s->thread.joinable()) s->thread.join();
  dispatch();
  if (failure) std::rethrow_exception(failure);
  make_progress("done");
  checkpoint = save("latest.pt");
  if (should_stop() && learner.updates() < total_updates) {
    // Stopped before the end: what a resumed run needs besides the parameters.
    const auto dir = std::filesystem::path(options.out_dir);
    learner.save_optimizers((dir / "resume_optimizers.pt").string());
    replay.save((dir / "resume_replay.bin").string());
    write_file_atomically((dir / kResumeStateFile).string(),
                          nlohmann::json{{"updates", learner.updates()}, {"optimizers", "resume_optimizers.pt"},
                                         {"replay", "resume_replay.bin"}, {"replay_steps", replay.size()}}
                              .dump(2));
    if (hooks.on_log)
      hooks.on_log("saved the resume state at update " + std::to_string(learner.updates()) + ": replay of " +
                   std::to_string(replay.size()) + " steps and the optimisers");
  }
  // The last report, unless the loop just made it at this update (a curve has each update once).
  if (hooks.on_progress && learner.updates() != last_reported) hooks.on_progress(progress);

  LearnerResult result;
  result.last = progress;
  result.checkpoint = checkpoint;
  result.seconds = since(start);
  for (const auto& s : slots) result.clients.push_back(s->stats);
  return result;
}

// ---------------------------------------------------------------------------------------------
// Clients

namespace {

// The client's side of the parameter stream: a thread keeps a receive posted and holds the newest
// version until the acting loop takes it; the farewell (the answer to the goodbye) ends it.
class ParameterInbox {
 public:
  ParameterInbox(PairLink& link, std::int64_t parameter_count) : link_(link), count_(parameter_count) {
    thread_ = std::thread([this] { receive(); });
  }
  ~ParameterInbox() {
    if (thread_.joinable()) thread_.join();
  }
  // Copies a version newer than the one taken last into `parameters`; returns it, or 0 when none.
  std::int64_t take(const std::vector<torch::Tensor>& parameters) {
    std::lock_guard lock(mutex_);
    if (!fresh_) return 0;
    fresh_ = false;
    unflatten_parameters(latest_, parameters);
    return version_;
  }
  // Waits for the first version (or the link's failure, or the deadline).
  void wait_first(double timeout_s, const std::string& who) {
    std::unique_lock lock(mutex_);
    const bool arrived = changed_.wait_for(lock, std::chrono::milliseconds(static_cast<long long>(timeout_s * 1000)),
                                           [this] { return fresh_ || !error_.empty(); });
    SEGNAV_CHECK(error_.empty(), who + ": " + error_);
    SEGNAV_CHECK(arrived, who + ": no parameters from the learner within " + std::to_string(timeout_s) + " s");
  }
  void wait_farewell() {
    if (thread_.joinable()) thread_.join();
  }
  std::vector<std::int64_t> versions() {
    std::lock_guard lock(mutex_);
    return versions_;
  }

 private:
  void receive() {
    auto message = empty_parameters_message(count_);
    while (true) {
      try {
        link_.recv(message, kTagParameters, 24 * 3600.0);
      } catch (const std::exception& e) {
        std::lock_guard lock(mutex_);
        error_ = e.what();
        changed_.notify_all();
        return;
      }
      const auto v = parameters_version(message);
      std::lock_guard lock(mutex_);
      if (v == kFarewell) return;
      latest_ = parameters_payload(message).clone();
      version_ = v;
      fresh_ = true;
      versions_.push_back(v);
      changed_.notify_all();
    }
  }

  PairLink& link_;
  std::int64_t count_;
  std::mutex mutex_;
  std::condition_variable changed_;
  torch::Tensor latest_;
  std::int64_t version_ = 0;
  bool fresh_ = false;
  std::string error_;
  std::vector<std::int64_t> versions_;
  std::thread thread_;
};

struct ClientSession {
  ControlStore& store;
  PairLink& link;
  SacPolicy& policy;
  ParameterInbox& inbox;
  std::vector<torch::Tensor> parameters;
  ClientResult& result;
  std::int64_t version = 0;

  // Loads a parameter version that has arrived; true when one did.
  bool poll() {
    const auto v = inbox.take(parameters);
    if (v == 0) return false;
    version = v;
    return true;
  }
  bool stop_raised() { return store.has(kStopKey); }
};

// Keeps a loop at most `per_s` iterations per second (0: no cap).
class RateCap {
 public:
  explicit RateCap(double per_s) : per_s_(per_s), start_(Clock::now()) {}
  void tick() {
    if (per_s_ <= 0) return;
    ++count_;
    const auto due = start_ + std::chrono::duration<double>(static_cast<double>(count_) / per_s_);
    if (due > Clock::now()) std::this_thread::sleep_until(due);
  }

 private:
  double per_s_;
  Clock::time_point start_;
  long long count_ = 0;
};

void run_worker_loop(const SacConfig& config, ClientSession& session, const ClientOptions& o) {
  const auto& tc = config.train;
  const auto scenes = sim::env::scene_list(tc.scenes);
  SEGNAV_CHECK(!scenes.empty(), "train.scenes '" + tc.scenes + "' holds no scene");
  const int envs = tc.envs_per_worker;
  const std::int64_t id = session.result.id;
  long long rotation = 0;
  auto make_envs = [&] {
    sim::env::VectorEnvConfig vc;
    vc.task = config.task;
    vc.sensors = sac_sensors();
    vc.threads = 1;
    vc.seed = tc.seed * 1000003 + static_cast<std::uint64_t>(id) * 1009 + static_cast<std::uint64_t>(rotation);
    const long long first = (id - 1) * envs + rotation * envs * std::max(1, tc.workers);
    for (int k = 0; k < envs; ++k)
      vc.scene_ids.push_back(scenes[static_cast<std::size_t>((first + k) % static_cast<long long>(scenes.size()))]);
    return std::make_unique<sim::env::VectorEnv>(vc);
  };
  auto env = make_envs();
  FrameStacker stack(envs, config.model.frame_stack, config.task.camera.height, config.task.camera.width,
                     config.sensor_size());
  stack.push(env->observations());
  const TransitionCodec codec(config);
  TransitionChunk chunk;
  chunk.client = id;
  chunk.records.resize(static_cast<std::size_t>(codec.records_per_chunk()));
  std::vector<float> returns(static_cast<std::size_t>(envs), 0.f);
  std::vector<std::uint8_t> starts(static_cast<std::size_t>(envs));
  std::vector<std::array<float, 2>> commands(static_cast<std::size_t>(envs));
  long long steps_since_rotation = 0;
  RateCap cap(tc.client_steps_per_s);
  const std::size_t frame_bytes = static_cast<std::size_t>(config.task.camera.height) * config.task.camera.width * 3;
  while (true) {
    for (int t = 0; t < tc.chunk_steps; ++t) {
      session.poll();
      starts = env->observations().episode_start;
      const auto actions = session.policy->act(stack.frames(), stack.sensors(), false).contiguous();
      const auto* a = actions.data_ptr<float>();
      for (int i = 0; i < envs; ++i) {
        auto& r = chunk.records[static_cast<std::size_t>(t * envs + i)];
        r.frame.assign(stack.newest_frame(i), stack.newest_frame(i) + frame_bytes);
        r.sensors.assign(stack.newest_sensors(i), stack.newest_sensors(i) + config.sensor_size());
        r.action[0] = a[2 * i];
        r.action[1] = a[2 * i + 1];
        r.env = i;
        r.episode_start = starts[static_cast<std::size_t>(i)];
        commands[static_cast<std::size_t>(i)] = velocity_command(a + 2 * i, config.task);
      }
      const auto& obs = env->step_continuous(commands);
      for (int i = 0; i < envs; ++i) {
        const auto k = static_cast<std::size_t>(i);
        auto& r = chunk.records[static_cast<std::size_t>(t * envs + i)];
        r.reward = obs.reward[k];
        returns[k] += r.reward;
        r.episode_end = obs.done[k];
        r.episode_return = r.success = r.spl = 0;
        if (obs.done[k] && obs.outcome[k]) {
          const auto m = sim::task::compute_metrics(*obs.outcome[k], config.task.success_distance);
          r.episode_return = returns[k];
          r.success = m.success;
          r.spl = m.spl;
          returns[k] = 0;
          ++session.result.episodes;
        }
      }
      stack.push(obs);
      cap.tick();
    }
    chunk.sequence = session.result.messages;
    chunk.version = session.version;
    session.link.send(codec.encode(chunk), kTagTransitions);
    ++session.result.messages;
    session.result.transitions += static_cast<long long>(chunk.records.size());
    if (o.max_messages >= 0 && session.result.messages >= o.max_messages) {
      session.result.ended = "max_messages";
      break;
    }
    if (session.stop_raised()) {
      session.result.ended = "stop";
      break;
    }
    steps_since_rotation += tc.chunk_steps;
    if (tc.scene_rotation_steps > 0 && steps_since_rotation >= tc.scene_rotation_steps) {
      ++rotation;
      steps_since_rotation = 0;
      env = make_envs();
      std::fill(returns.begin(), returns.end(), 0.f);
      stack.push(env->observations());
    }
  }
  chunk.sequence = kGoodbye;
  session.link.send(codec.encode(chunk), kTagTransitions);
}

void run_evaluator_loop(const SacConfig& config, ClientSession& session, const ClientOptions& o) {
  const auto& tc = config.train;
  const auto episodes = sac_episodes(config, tc.eval_scenes, tc.eval_episodes_per_scene, tc.seed + 17, 1);
  std::map<std::string, std::int64_t> scene_index;
  for (const auto& e : episodes) scene_index.emplace(e.scene_id, static_cast<std::int64_t>(scene_index.size()));
  bool done = false;
  long long steps = 0, index = 0;
  RateCap cap(tc.client_steps_per_s);
  while (!done) {
    sim::env::EvaluationHooks hooks;
    hooks.on_episode = [&](const sim::task::EpisodeOutcome& outcome) {
      const auto m = sim::task::compute_metrics(outcome, config.task.success_distance);
      EvaluationReport r;
      r.client = session.result.id;
      r.version = session.version;
      r.success = m.success;
      r.spl = m.spl;
      r.soft_spl = m.soft_spl;
      r.steps = m.steps;
      r.collisions = m.collisions;
      r.scene = scene_index[outcome.scene_id];
      r.episode = index++;
      session.link.send(r.encode(), kTagEvaluation);
      ++session.result.messages;
      ++session.result.episodes;
    };
    hooks.on_step = [&](sim::env::VectorEnv&) {
      cap.tick();
      session.poll();
      if (o.max_messages >= 0 && session.result.messages >= o.max_messages) {
        session.result.ended = "max_messages";
        done = true;
      } else if (++steps % 32 == 0 && session.stop_raised()) {
        session.result.ended = "stop";
        done = true;
      }
      return !done;
    };
    evaluate_sac(session.policy, config, episodes, tc.envs_per_worker, 1, torch::kCPU, true, hooks);
  }
  EvaluationReport goodbye;
  goodbye.client = session.result.id;
  goodbye.episode = kGoodbye;
  session.link.send(goodbye.encode(), kTagEvaluation);
}

}  // namespace

ClientResult run_client(const ClientOptions& o) {
  auto store = ControlStore::join(o.master_addr, o.master_port, o.join_timeout_s);
  // A learner bound to loopback serves its store on every address but opens its Gloo links on
  // loopback only: a client that reached it from elsewhere would wait on links it cannot open.
  const std::string learner_addr = store.get(kLearnerAddressKey);
  SEGNAV_CHECK(!rl::is_loopback_address(learner_addr) || rl::is_loopback_address(o.master_addr),
               "the learner at " + o.master_addr + ":" + std::to_string(o.master_port) + " is bound to loopback (" +
                   learner_addr + "): its links cannot be reached from another machine. Start the learner with "
                   "--master-addr set to an address this machine routes to (e.g. its host name)");
  const auto config = SacConfig::from_json(nlohmann::json::parse(store.get("sac/config")));
  if (o.threads > 0 || config.train.worker_threads > 0)
    set_calling_thread_torch_threads(o.threads > 0 ? o.threads : config.train.worker_threads);
  ClientResult result;
  result.id = store.add(kClientsKey, 1);
  store.set(client_key(result.id) + "/role", client_role_name(o.role));
  store.set(client_key(result.id) + "/pid", std::to_string(::getpid()));
  torch::manual_seed(config.train.seed * 7919 + static_cast<std::uint64_t>(result.id));
  PairLink link(store, result.id, false);
  SacPolicy policy(config.model, config.sensor_size());
  policy->eval();
  const auto parameters = policy->acting_parameters();
  ParameterInbox inbox(link, parameter_count(parameters));
  ClientSession session{store, link, policy, inbox, parameters, result};
  // The current parameters come first.
  inbox.wait_first(config.train.timeout_s, role_and_id(o.role, result.id));
  session.poll();
  if (o.role == ClientRole::kWorker) run_worker_loop(config, session, o);
  else run_evaluator_loop(config, session, o);
  // The goodbye is sent: the learner answers with the farewell, which ends the inbox.
  inbox.wait_farewell();
  result.versions = inbox.versions();
  return result;
}

}  // namespace segnav::models::sac
