#include "models/sac/sac_client.h"

#include <unistd.h>

#include "models/core/torch_runtime.h"
#include "models/rl/data_parallel.h"
#include "models/sac/sac_messages.h"
#include "sims/core/check.h"

namespace segnav::models::sac {

nlohmann::json ClientResult::to_json() const {
  return {{"id", id}, {"messages", messages}, {"transitions", transitions}, {"episodes", episodes},
          {"versions_received", versions.size()}, {"first_version", versions.empty() ? 0 : versions.front()},
          {"last_version", versions.empty() ? 0 : versions.back()}, {"ended", ended}};
}

ParameterInbox::ParameterInbox(PairLink& link, std::int64_t parameter_count) : link_(link), count_(parameter_count) {
  thread_ = std::thread([this] { receive(); });
}

ParameterInbox::~ParameterInbox() {
  if (thread_.joinable()) thread_.join();
}

std::int64_t ParameterInbox::take(const std::vector<torch::Tensor>& parameters) {
  std::lock_guard lock(mutex_);
  if (!fresh_) return 0;
  fresh_ = false;
  unflatten_parameters(latest_, parameters);
  return version_;
}

void ParameterInbox::wait_first(double timeout_s, const std::string& who) {
  std::unique_lock lock(mutex_);
  const bool arrived = changed_.wait_for(lock, std::chrono::milliseconds(static_cast<long long>(timeout_s * 1000)),
                                         [this] { return fresh_ || !error_.empty(); });
  SEGNAV_CHECK(error_.empty(), who + ": " + error_);
  SEGNAV_CHECK(arrived, who + ": no parameters from the learner within " + std::to_string(timeout_s) + " s");
}

void ParameterInbox::wait_farewell() {
  if (thread_.joinable()) thread_.join();
}

std::vector<std::int64_t> ParameterInbox::versions() {
  std::lock_guard lock(mutex_);
  return versions_;
}

void ParameterInbox::receive() {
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
