// A distributed SAC run on loopback (a learner and two workers as threads, each with its own store
// client and Gloo link): every transition delivered exactly once, parameter versions in order, a
// late joiner starting from the current version, and the snapshots it keeps scored on val.
#include "models/sac/sac_distributed.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <filesystem>
#include <string>
#include <thread>
#include <vector>

#include "models/sac/sac_selection.h"
#include "tests/unit/models/sac/sac_test_support.h"

namespace segnav::models::sac {
namespace {

using test::tiny_config;

TEST(SacDistributed, TwoWorkersDeliverEveryTransitionOnceAndGetVersionsInOrder) {
  LearnerOptions o;
  o.config = tiny_config();
  o.config.train.snapshot_every = 20;
  o.config.sac.augment_shift = 2;
  o.out_dir = ::testing::TempDir() + "/sac_two_workers";
  std::filesystem::remove_all(o.out_dir);
  std::atomic<int> port{0};
  std::atomic<long long> version_seen{0};
  LearnerHooks hooks;
  hooks.on_listening = [&](int p) { port = p; };
  hooks.on_progress = [&](const SacProgress& p) { version_seen = p.version; };
  LearnerResult learned;
  std::string learner_error;
  std::thread learner([&] {
    try {
      learned = run_learner(o, hooks);
    } catch (const std::exception& e) {
      learner_error = e.what();
    }
  });
  while (port == 0) std::this_thread::sleep_for(std::chrono::milliseconds(5));
  std::vector<ClientResult> results(2);
  std::vector<std::string> errors(2);
  std::atomic<int> clients_ended{0};
  auto client = [&](int k) {
    try {
      ClientOptions c;
      c.master_port = port;
      c.threads = 1;
      results[static_cast<std::size_t>(k)] = run_client(c);
    } catch (const std::exception& e) {
      errors[static_cast<std::size_t>(k)] = e.what();
    }
    ++clients_ended;
  };
  std::thread first(client, 0);
  // The second joins late, once the learner has pushed a few versions.
  while (version_seen < 3 && clients_ended == 0) std::this_thread::sleep_for(std::chrono::milliseconds(5));
  std::thread second(client, 1);
  first.join();
  second.join();
  learner.join();
  ASSERT_EQ(errors[0], "");
  ASSERT_EQ(errors[1], "");
  ASSERT_EQ(learner_error, "");
  EXPECT_EQ(learned.last.updates, 60);
  ASSERT_EQ(learned.clients.size(), 2u);
  long long delivered = 0;
  for (const auto& c : learned.clients) {
    const auto& sent = results[static_cast<std::size_t>(c.id == results[0].id ? 0 : 1)];
    EXPECT_EQ(c.messages, sent.messages) << c.to_json();
    EXPECT_EQ(c.transitions, sent.transitions) << c.to_json();
    EXPECT_EQ(c.duplicates, 0) << c.to_json();
    EXPECT_EQ(c.gaps, 0) << c.to_json();
    EXPECT_TRUE(c.said_goodbye) << c.to_json();
    EXPECT_EQ(sent.ended, "stop");
    delivered += c.transitions;
  }
  EXPECT_EQ(learned.last.env_steps, delivered);
  for (const auto& r : results) {
    ASSERT_FALSE(r.versions.empty());
    for (std::size_t i = 1; i < r.versions.size(); ++i) EXPECT_LT(r.versions[i - 1], r.versions[i]);
  }
  const auto& late = results[0].versions.front() == 1 ? results[1] : results[0];
  EXPECT_GE(late.versions.front(), 3);  // the late joiner starts from the current version
  EXPECT_EQ(std::min(results[0].versions.front(), results[1].versions.front()), 1);

  // Snapshots every 20 updates, listed in update order; selection picks the highest val SPL.
  const auto snapshots = list_snapshots(o.out_dir + "/snapshots");
  ASSERT_EQ(snapshots.size(), 3u);
  SnapshotSelectionRequest request;
  EXPECT_EQ(request.scenes, "val-select:16") << "snapshots are chosen on the selection split";
  request.checkpoints = snapshots;
  request.scenes = "val-select:2";
  request.episodes_per_scene = 1;
  request.envs = 2;
  request.threads = 1;
  const auto selection = select_snapshot(request);
  ASSERT_EQ(selection.scores.size(), 3u);
  double best_spl = -1;
  for (std::size_t k = 0; k < 3; ++k) {
    EXPECT_EQ(selection.scores[k].updates, 20 * static_cast<long long>(k + 1));
    EXPECT_EQ(selection.scores[k].checkpoint, snapshots[k]);
    best_spl = std::max(best_spl, selection.scores[k].spl["mean"].get<double>());
  }
  EXPECT_EQ(selection.scores[selection.best].spl["mean"].get<double>(), best_spl);
  EXPECT_EQ(selection.to_json()["best"], snapshots[selection.best]);
}

}  // namespace
}  // namespace segnav::models::sac
