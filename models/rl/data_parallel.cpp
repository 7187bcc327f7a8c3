#define USE_C10D_GLOO 1
#include "models/rl/data_parallel.h"

#include <arpa/inet.h>
#include <netinet/in.h>
#include <sys/socket.h>
#include <unistd.h>

#include <chrono>
#include <torch/csrc/distributed/c10d/ProcessGroupGloo.hpp>
#include <torch/csrc/distributed/c10d/TCPStore.hpp>

#include "sims/core/check.h"

namespace segnav::models::rl {

struct DataParallel::Impl {
  c10::intrusive_ptr<c10d::Store> store;
  c10::intrusive_ptr<c10d::ProcessGroupGloo> group;
};

DataParallel::DataParallel(const DistributedConfig& config) : config_(config), impl_(std::make_unique<Impl>()) {
  SEGNAV_CHECK(config.world_size >= 1, "--world-size must be at least 1");
  SEGNAV_CHECK(config.rank >= 0 && config.rank < config.world_size,
               "--rank " + std::to_string(config.rank) + " is outside 0.." + std::to_string(config.world_size - 1));
  SEGNAV_CHECK(config.master_port > 0 && config.master_port < 65536, "--master-port must be in 1..65535");
  SEGNAV_CHECK(config.timeout_s > 0, "the distributed timeout must be positive");
  const auto timeout = std::chrono::milliseconds(static_cast<long long>(config.timeout_s * 1000));
  const std::string where = "rank " + std::to_string(config.rank) + "/" + std::to_string(config.world_size) + " at " +
                            config.master_addr + ":" + std::to_string(config.master_port);
  try {
    c10d::TCPStoreOptions opts;
    opts.port = static_cast<std::uint16_t>(config.master_port);
    opts.isServer = config.rank == 0;
    opts.numWorkers = static_cast<std::size_t>(config.world_size);
    opts.waitWorkers = true;
    opts.timeout = timeout;
    impl_->store = c10::make_intrusive<c10d::TCPStore>(config.master_addr, opts);
    auto options = c10d::ProcessGroupGloo::Options::create(timeout);
    // Loopback rendezvous: bind Gloo to loopback too; otherwise to this host's address.
    const bool loopback = is_loopback_address(config.master_addr);
    options->devices.push_back(loopback ? c10d::ProcessGroupGloo::createDeviceForHostname("127.0.0.1")
                                        : c10d::ProcessGroupGloo::createDefaultDevice());
    options->threads = 1;
    impl_->group = c10::make_intrusive<c10d::ProcessGroupGloo>(impl_->store, config.rank, config.world_size, options);
  } catch (const std::exception& e) {
    throw Error(where + ": rendezvous failed within " + std::to_string(config.timeout_s) +
                " s (are all ranks started with the same --master-addr/--master-port/--world-size?): " + e.what());
  }
}

DataParallel::~DataParallel() = default;

void DataParallel::run(const std::string& what, const std::function<void()>& collective) {
  const auto start = std::chrono::steady_clock::now();
  try {
    collective();
  } catch (const std::exception& e) {
    std::string message = e.what();
    if (auto nl = message.find('\n'); nl != std::string::npos) message.resize(nl);
    throw PeerLostError("rank " + std::to_string(config_.rank) + "/" + std::to_string(config_.world_size) + ": " + what +
                " failed: a peer rank died or did not answer within " + std::to_string(config_.timeout_s) + " s (" +
                message + ")");
  }
  seconds_ += std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
}

void DataParallel::broadcast_parameters(const std::vector<torch::Tensor>& parameters) {
  if (config_.world_size == 1 || parameters.empty()) return;
  torch::NoGradGuard no_grad;
  std::vector<torch::Tensor> flat_list;
  for (const auto& p : parameters) flat_list.push_back(p.detach().reshape({-1}).cpu());
  std::vector<torch::Tensor> flat{torch::cat(flat_list)};
  run("broadcast of the initial parameters", [&] { impl_->group->broadcast(flat)->wait(); });
  std::int64_t offset = 0;
  for (const auto& p : parameters) {
    p.copy_(flat[0].slice(0, offset, offset + p.numel()).view_as(p));
    offset += p.numel();
  }
}

void DataParallel::average_gradients(const std::vector<torch::Tensor>& parameters) {
  if (config_.world_size == 1) return;
  torch::NoGradGuard no_grad;
  // One flat buffer, one all-reduce per step: small models are latency-bound.
  std::vector<torch::Tensor> grads;
  for (const auto& p : parameters)
    grads.push_back(p.grad().defined() ? p.grad().reshape({-1}).cpu() : torch::zeros({p.numel()}));
  std::vector<torch::Tensor> flat{torch::cat(grads)};
  run("gradient all-reduce", [&] { impl_->group->allreduce(flat)->wait(); });
  flat[0].div_(config_.world_size);
  std::int64_t offset = 0;
  for (const auto& p : parameters) {
    auto g = flat[0].slice(0, offset, offset + p.numel()).view_as(p).to(p.device());
    if (p.grad().defined()) p.mutable_grad().copy_(g);
    else p.mutable_grad() = g.clone();
    offset += p.numel();
  }
}

std::vector<double> DataParallel::sum(const std::vector<double>& values) {
  if (config_.world_size == 1 || values.empty()) return values;
  std::vector<torch::Tensor> t{torch::tensor(values, torch::kDouble)};
  run("metric all-reduce", [&] { impl_->group->allreduce(t)->wait(); });
  return std::vector<double>(t[0].data_ptr<double>(), t[0].data_ptr<double>() + values.size());
}

int free_loopback_port() {
  const int fd = ::socket(AF_INET, SOCK_STREAM, 0);
  SEGNAV_CHECK(fd >= 0, "cannot open a socket to find a free port");
  sockaddr_in addr{};
  addr.sin_family = AF_INET;
  addr.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  addr.sin_port = 0;
  socklen_t len = sizeof(addr);
  const bool ok = ::bind(fd, reinterpret_cast<sockaddr*>(&addr), sizeof(addr)) == 0 &&
                  ::getsockname(fd, reinterpret_cast<sockaddr*>(&addr), &len) == 0;
  ::close(fd);
  SEGNAV_CHECK(ok, "cannot bind a loopback socket to find a free port");
  return ntohs(addr.sin_port);
}

}  // namespace segnav::models::rl
