// A SAC client refuses a learner bound to loopback that it reached through another address, and
// the learner gives up when no worker joins.
#include "models/sac/sac_distributed.h"

#include <arpa/inet.h>
#include <gtest/gtest.h>
#include <ifaddrs.h>
#include <netinet/in.h>

#include <atomic>
#include <chrono>
#include <string>
#include <thread>

#include "models/rl/data_parallel.h"
#include "models/rl/distributed_config.h"
#include "sims/core/check.h"
#include "tests/unit/models/sac/sac_test_support.h"

namespace segnav::models::sac {
namespace {

using test::tiny_config;

// This machine's first IPv4 address that is not loopback, or "".
std::string routable_address() {
  ifaddrs* list = nullptr;
  if (::getifaddrs(&list) != 0) return "";
  std::string found;
  for (ifaddrs* a = list; a && found.empty(); a = a->ifa_next) {
    if (!a->ifa_addr || a->ifa_addr->sa_family != AF_INET) continue;
    char text[INET_ADDRSTRLEN] = {};
    ::inet_ntop(AF_INET, &reinterpret_cast<sockaddr_in*>(a->ifa_addr)->sin_addr, text, sizeof text);
    if (!rl::is_loopback_address(text)) found = text;
  }
  ::freeifaddrs(list);
  return found;
}

TEST(SacDistributed, AWorkerReachingALearnerBoundToLoopbackFromElsewhereIsRefused) {
  const std::string elsewhere = routable_address();
  if (elsewhere.empty()) GTEST_SKIP() << "this machine has no address but loopback";
  LearnerOptions o;
  o.config = tiny_config();
  o.config.train.timeout_s = 4;  // no worker will join: the learner gives up after this
  o.out_dir = ::testing::TempDir() + "/sac_loopback";
  o.master_addr = "127.0.0.1";
  o.master_port = rl::free_loopback_port();
  std::atomic<bool> listening{false};
  std::string learner_error;
  std::thread learner([&] {
    LearnerHooks hooks;
    hooks.on_listening = [&](int) { listening = true; };
    try {
      run_learner(o, hooks);
    } catch (const std::exception& e) {
      learner_error = e.what();
    }
  });
  while (!listening) std::this_thread::sleep_for(std::chrono::milliseconds(10));
  ClientOptions c;
  c.master_addr = elsewhere;
  c.master_port = o.master_port;
  c.join_timeout_s = 5;
  std::string refusal;
  try {
    run_client(c);
  } catch (const Error& e) {
    refusal = e.what();
  }
  learner.join();
  EXPECT_NE(refusal.find("is bound to loopback (127.0.0.1)"), std::string::npos) << refusal;
  EXPECT_NE(refusal.find("--master-addr"), std::string::npos) << refusal;
  EXPECT_NE(learner_error.find("no rollout worker joined"), std::string::npos) << learner_error;
  EXPECT_TRUE(rl::is_loopback_address("127.0.0.1") && rl::is_loopback_address("localhost") && rl::is_loopback_address("::1"));
  EXPECT_FALSE(rl::is_loopback_address(elsewhere));
}

}  // namespace
}  // namespace segnav::models::sac
