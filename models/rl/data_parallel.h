// DD-PPO's data parallelism with libtorch's c10d ProcessGroupGloo: every rank collects its own
// rollouts; gradients are averaged by one Gloo all-reduce per optimiser step, and rank 0's initial
// parameters are broadcast to all. Rendezvous through a TCPStore served by rank 0. Every collective
// has the configured timeout; a failure (a peer that died, or none that answered in time) throws
// segnav::Error naming the rank and the cause.
#pragma once

#include <memory>
#include <torch/torch.h>
#include <vector>

#include "models/rl/distributed_config.h"

namespace segnav::models::rl {

class DataParallel {
 public:
  explicit DataParallel(const DistributedConfig& config);  // blocks until every rank has joined
  ~DataParallel();

  int rank() const { return config_.rank; }
  int world_size() const { return config_.world_size; }

  void broadcast_parameters(const std::vector<torch::Tensor>& parameters);  // rank 0's values to all
  void average_gradients(const std::vector<torch::Tensor>& parameters);    // mean over ranks
  // Element-wise sums over ranks (episode counts, metric totals).
  std::vector<double> sum(const std::vector<double>& values);
  double seconds() const { return seconds_; }  // time spent in collectives so far

 private:
  void run(const std::string& what, const std::function<void()>& collective);

  DistributedConfig config_;
  struct Impl;
  std::unique_ptr<Impl> impl_;
  double seconds_ = 0;
};

// A TCP port on 127.0.0.1 that was free a moment ago (tests and benchmarks on loopback).
int free_loopback_port();

}  // namespace segnav::models::rl
