// The SAC run's transport, all on libtorch's c10d: a TCPStore served by the learner is the
// rendezvous and the control plane (the config, who joined, the stop flag), and every client
// (rollout worker or evaluation agent) gets a Gloo process group of its own with the learner
// (rank 0 learner, rank 1 client) over which tensors travel: transition chunks and evaluation
// reports up, parameter versions down. A pair group per client means a client may join at any
// time (it gets the current parameters first) and one that dies fails only its own link: the
// learner logs it and goes on.
#pragma once

#include <torch/torch.h>

#include <chrono>
#include <memory>
#include <string>
#include <vector>

namespace segnav::models::sac {

enum class ClientRole { kWorker, kEvaluator };
const char* client_role_name(ClientRole role);

// The store: served (learner) or joined (clients). Errors name the address.
class ControlStore {
 public:
  static ControlStore serve(const std::string& addr, int port, double timeout_s);
  static ControlStore join(const std::string& addr, int port, double timeout_s);
  ~ControlStore();
  ControlStore(ControlStore&&) noexcept;

  void set(const std::string& key, const std::string& value);
  std::string get(const std::string& key);  // waits up to the timeout
  bool has(const std::string& key);
  std::int64_t add(const std::string& key, std::int64_t value);
  const std::string& addr() const { return addr_; }
  int port() const { return port_; }
  double timeout_s() const { return timeout_s_; }

  struct Impl;
  Impl& impl() { return *impl_; }

 private:
  ControlStore(std::string addr, int port, double timeout_s, std::unique_ptr<Impl> impl);
  std::string addr_;
  int port_;
  double timeout_s_;
  std::unique_ptr<Impl> impl_;
};

// One learner-client pair group. Tensors must be contiguous CPU tensors of the size both sides
// agreed on (the messages in sac_messages.h).
class PairLink {
 public:
  // Blocks until both sides have joined link `client_id` (or the store's timeout passes).
  PairLink(ControlStore& store, std::int64_t client_id, bool learner_side);
  ~PairLink();

  // Blocking send / receive; throw segnav::Error naming the link on a dead peer or a timeout.
  // (Gloo completes point-to-point work only inside wait(), so whoever must not block runs these
  // on a thread of its own.) A send and a receive may run at once on two threads.
  void send(torch::Tensor tensor, int tag);
  void recv(torch::Tensor tensor, int tag, double timeout_s);
  std::int64_t client_id() const { return client_id_; }

 private:
  std::int64_t client_id_;
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

inline constexpr int kTagTransitions = 1, kTagParameters = 2, kTagEvaluation = 3;

}  // namespace segnav::models::sac
