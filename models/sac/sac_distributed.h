// The distributed SAC run (the embodiment paper, Sec. 3.1): rollout workers run environments with
// the latest actor and stream their transitions to the learner; the learner fills its replay,
// updates, and pushes parameter versions to the workers and to evaluation agents, which run the
// deterministic policy on held-out episodes and report each finished episode (SR, SPL) live.
// Transport: sac_link.h (a TCPStore and one Gloo pair group per client).
//
// A client joins whenever it starts and gets the current parameters first; one that dies (its
// link fails or stays silent for train.timeout_s) is logged and dropped, and the learner goes on.
// At the end the learner raises the stop flag; each client sends a goodbye message and exits.
//
// By stage: sac_learner.cpp (the learner), sac_client.cpp (a client joining, and its inbox of
// parameter versions), sac_worker.cpp (the rollout worker's loop), sac_evaluator.cpp (the
// evaluation agent's loop); what both sides agree on is in sac_protocol.h.
#pragma once

#include <functional>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "models/sac/sac_config.h"
#include "models/sac/sac_link.h"
#include "models/sac/sac_messages.h"
#include "models/sac/sac_update.h"

namespace segnav::models::sac {

// What the learner knows of one client's stream.
struct ClientStats {
  std::int64_t id = 0;
  ClientRole role = ClientRole::kWorker;
  std::int64_t pid = 0;
  long long messages = 0, transitions = 0, episodes = 0;
  long long duplicates = 0, gaps = 0;  // sequence numbers seen twice, or skipped
  long long last_version_pushed = 0;
  bool alive = false, said_goodbye = false;
  std::string lost;  // why the link ended, where it did not end with a goodbye
  nlohmann::json to_json() const;
};

struct SacProgress {
  long long updates = 0, total_updates = 0, env_steps = 0, version = 0;
  double elapsed_s = 0, eta_s = 0, updates_per_s = 0, env_steps_per_s = 0;
  std::vector<std::pair<std::int64_t, double>> worker_steps_per_s;  // (client, steps/s) over the last interval
  double train_return = 0, train_success = 0, train_spl = 0;  // last 100 training episodes
  int train_episodes = 0;
  double eval_success = 0, eval_spl = 0;  // last 100 evaluation episodes
  int eval_episodes = 0;
  SacUpdateStats last;
  // Seconds of the learner's main loop spent on transport (packing and posting parameters,
  // waiting for transitions once learning has started) as a fraction of its time since then.
  double transport_fraction = 0;
  double replay_fill = 0;  // steps held / capacity
  double learning_s = 0;   // seconds since learning started (after the warm-up)
  long long learning_env_steps = 0;  // transitions delivered since then
  int workers_alive = 0, evaluators_alive = 0;
  std::string phase;  // "warm-up" until learning starts, then "learning"
  nlohmann::json to_json() const;
};

struct LearnerOptions {
  SacConfig config;
  bool config_given = true;
  std::string resume;
  std::string out_dir = "runs/sac";
  std::string device = "cpu";
  std::string master_addr = "127.0.0.1";
  int master_port = 0;  // 0: a free loopback port
  long long max_updates = -1;
};

struct LearnerHooks {
  std::function<void(int port)> on_listening;  // the store is up: start local clients now
  std::function<void(const SacProgress&)> on_progress;
  std::function<void(const std::string&)> on_log;  // joins, losses
  // The first live worker's environment 0, frame by frame (at most every 0.2 s): H x W x 3 RGB.
  std::function<void(const std::vector<std::uint8_t>& rgb, int height, int width)> on_frame;
  std::function<void(const EvaluationReport&)> on_evaluation;
  std::function<void(const TransitionRecord&, std::int64_t client)> on_episode;  // a training episode ended
  std::function<void(const std::string& path, const SacProgress&)> on_checkpoint;
  std::function<bool()> should_stop;
};

struct LearnerResult {
  SacProgress last;
  std::string checkpoint;
  double seconds = 0;
  std::vector<ClientStats> clients;
  nlohmann::json to_json() const;
};

// A learner stopped before its last update (hooks.should_stop) also writes its resume state
// beside latest.pt: the replay (resume_replay.bin), the optimisers (resume_optimizers.pt) and
// kResumeStateFile naming them with the update they belong to; resuming from that latest.pt
// loads them.
LearnerResult run_learner(const LearnerOptions& options, const LearnerHooks& hooks = {});
inline constexpr const char* kResumeStateFile = "resume_state.json";
// A kept snapshot's path under the learner's out folder (train.snapshot_every):
// "snapshots/update_0008000.pt".
std::string snapshot_file(long long updates);

struct ClientOptions {
  ClientRole role = ClientRole::kWorker;
  std::string master_addr = "127.0.0.1";
  int master_port = 29500;
  double join_timeout_s = 60;
  int threads = 0;                // torch threads (0: the config's worker_threads)
  long long max_messages = -1;    // stop after this many messages (tests)
};

struct ClientResult {
  std::int64_t id = 0;
  long long messages = 0, transitions = 0, episodes = 0;
  std::vector<std::int64_t> versions;  // parameter versions in the order they arrived
  std::string ended;                   // "stop" (the learner's flag), "max_messages", or the error
  nlohmann::json to_json() const;
};

// Throws segnav::Error when the learner is bound to loopback and this client reached it through
// another address: a learner for workers on other machines needs a routable --master-addr.
ClientResult run_client(const ClientOptions& options);

// The address the learner bound (its --master-addr), as it tells its clients.
inline constexpr const char* kLearnerAddressKey = "sac/learner_addr";

}  // namespace segnav::models::sac
