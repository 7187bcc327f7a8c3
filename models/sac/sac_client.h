// A SAC client's session with the learner (sac_distributed.h): its link, the acting policy and the
// parameter versions arriving on a thread of their own. run_client (sac_client.cpp) joins and
// hands the session to the worker's loop (sac_worker.cpp) or the evaluator's (sac_evaluator.cpp).
#pragma once

#include <torch/torch.h>

#include <condition_variable>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

#include "models/sac/sac_config.h"
#include "models/sac/sac_distributed.h"
#include "models/sac/sac_link.h"
#include "models/sac/sac_networks.h"
#include "models/sac/sac_protocol.h"

namespace segnav::models::sac {

// The client's side of the parameter stream: a thread keeps a receive posted and holds the newest
// version until the acting loop takes it; the farewell (the answer to the goodbye) ends it.
class ParameterInbox {
 public:
  ParameterInbox(PairLink& link, std::int64_t parameter_count);
  ~ParameterInbox();
  // Copies a version newer than the one taken last into `parameters`; returns it, or 0 when none.
  std::int64_t take(const std::vector<torch::Tensor>& parameters);
  // Waits for the first version (or the link's failure, or the deadline).
  void wait_first(double timeout_s, const std::string& who);
  void wait_farewell();
  std::vector<std::int64_t> versions();

 private:
  void receive();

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

// A rollout worker: runs train.envs_per_worker environments with the newest actor and streams
// their transitions in chunks until the stop flag (or options.max_messages), then says goodbye.
void run_worker_loop(const SacConfig& config, ClientSession& session, const ClientOptions& options);

// An evaluation agent: runs the deterministic policy on held-out episodes and reports each
// finished one, until the stop flag (or options.max_messages), then says goodbye.
void run_evaluator_loop(const SacConfig& config, ClientSession& session, const ClientOptions& options);

}  // namespace segnav::models::sac
