#include "models/sac/sac_link.h"

#include <torch/csrc/distributed/c10d/PrefixStore.hpp>
#include <torch/csrc/distributed/c10d/ProcessGroupGloo.hpp>
#include <torch/csrc/distributed/c10d/TCPStore.hpp>

#include "models/rl/distributed_config.h"
#include "sims/core/check.h"

namespace segnav::models::sac {

const char* client_role_name(ClientRole role) { return role == ClientRole::kWorker ? "worker" : "evaluator"; }

namespace {

std::chrono::milliseconds millis(double seconds) {
  return std::chrono::milliseconds(static_cast<long long>(seconds * 1000));
}

std::string first_line(const std::exception& e) {
  std::string m = e.what();
  if (auto nl = m.find('\n'); nl != std::string::npos) m.resize(nl);
  return m;
}

}  // namespace

struct ControlStore::Impl {
  c10::intrusive_ptr<c10d::Store> store;
};

ControlStore::ControlStore(std::string addr, int port, double timeout_s, std::unique_ptr<Impl> impl)
    : addr_(std::move(addr)), port_(port), timeout_s_(timeout_s), impl_(std::move(impl)) {}
ControlStore::~ControlStore() = default;
ControlStore::ControlStore(ControlStore&&) noexcept = default;

namespace {

std::unique_ptr<ControlStore::Impl> open_store(const std::string& addr, int port, double timeout_s, bool server) {
  SEGNAV_CHECK(port > 0 && port < 65536, "--master-port must be in 1..65535");
  c10d::TCPStoreOptions opts;
  opts.port = static_cast<std::uint16_t>(port);
  opts.isServer = server;
  opts.waitWorkers = false;
  opts.timeout = millis(timeout_s);
  auto impl = std::make_unique<ControlStore::Impl>();
  try {
    impl->store = c10::make_intrusive<c10d::TCPStore>(addr, opts);
  } catch (const std::exception& e) {
    throw Error(std::string(server ? "SAC learner: cannot serve the rendezvous store on " : "SAC client: no learner at ") +
                addr + ":" + std::to_string(port) + " within " + std::to_string(timeout_s) + " s (" + first_line(e) + ")");
  }
  return impl;
}

}  // namespace

ControlStore ControlStore::serve(const std::string& addr, int port, double timeout_s) {
  return ControlStore(addr, port, timeout_s, open_store(addr, port, timeout_s, true));
}

ControlStore ControlStore::join(const std::string& addr, int port, double timeout_s) {
  return ControlStore(addr, port, timeout_s, open_store(addr, port, timeout_s, false));
}

void ControlStore::set(const std::string& key, const std::string& value) {
  impl_->store->set(key, std::vector<std::uint8_t>(value.begin(), value.end()));
}

std::string ControlStore::get(const std::string& key) {
  try {
    const auto v = impl_->store->get(key);
    return std::string(v.begin(), v.end());
  } catch (const std::exception& e) {
    throw Error("SAC store at " + addr_ + ":" + std::to_string(port_) + ": no '" + key + "' (" + first_line(e) + ")");
  }
}

bool ControlStore::has(const std::string& key) { return impl_->store->check({key}); }

std::int64_t ControlStore::add(const std::string& key, std::int64_t value) { return impl_->store->add(key, value); }

struct PairLink::Impl {
  c10::intrusive_ptr<c10d::ProcessGroupGloo> group;
  int peer = 0;
  std::string name;
};

PairLink::PairLink(ControlStore& store, std::int64_t client_id, bool learner_side)
    : client_id_(client_id), impl_(std::make_unique<Impl>()) {
  impl_->peer = learner_side ? 1 : 0;
  impl_->name = "SAC link " + std::to_string(client_id) + (learner_side ? " (learner side)" : " (client side)");
  auto prefixed = c10::make_intrusive<c10d::PrefixStore>("sac/link/" + std::to_string(client_id), store.impl().store);
  auto options = c10d::ProcessGroupGloo::Options::create(millis(store.timeout_s()));
  const bool loopback = rl::is_loopback_address(store.addr());
  options->devices.push_back(loopback ? c10d::ProcessGroupGloo::createDeviceForHostname("127.0.0.1")
                                      : c10d::ProcessGroupGloo::createDefaultDevice());
  options->threads = 1;
  try {
    impl_->group = c10::make_intrusive<c10d::ProcessGroupGloo>(prefixed, learner_side ? 0 : 1, 2, options);
  } catch (const std::exception& e) {
    throw Error(impl_->name + ": the peer did not join within " + std::to_string(store.timeout_s()) + " s (" +
                first_line(e) + ")");
  }
}

PairLink::~PairLink() = default;

void PairLink::send(torch::Tensor tensor, int tag) {
  std::vector<at::Tensor> tensors{tensor.contiguous()};
  try {
    impl_->group->send(tensors, impl_->peer, tag)->wait();
  } catch (const std::exception& e) {
    throw Error(impl_->name + ": send failed, the peer is gone (" + first_line(e) + ")");
  }
}

void PairLink::recv(torch::Tensor tensor, int tag, double timeout_s) {
  SEGNAV_CHECK(tensor.is_contiguous(), impl_->name + ": receive into a contiguous tensor");
  std::vector<at::Tensor> tensors{tensor};
  try {
    impl_->group->recv(tensors, impl_->peer, tag)->wait(millis(timeout_s));
  } catch (const std::exception& e) {
    throw Error(impl_->name + ": nothing arrived within " + std::to_string(timeout_s) + " s or the peer is gone (" +
                first_line(e) + ")");
  }
}

}  // namespace segnav::models::sac
