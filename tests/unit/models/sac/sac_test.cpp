// SAC PointGoal: the target and loss formulas against hand values, the Polyak update, Weight
// Standardisation, the tanh-Gaussian log-probability, the replay buffer's windows, wrap-around and
// cap, and a distributed run on loopback (a learner and two workers as threads, each with its own
// store client and Gloo link): every transition delivered exactly once, parameter versions in
// order, a late joiner starting from the current version.
#include <arpa/inet.h>
#include <gtest/gtest.h>
#include <ifaddrs.h>
#include <netinet/in.h>

#include <atomic>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <map>
#include <set>
#include <thread>

#include "models/rl/data_parallel.h"
#include "models/sac/sac_distributed.h"
#include "models/sac/sac_replay.h"
#include "models/sac/sac_selection.h"
#include "models/sac/sac_update.h"
#include "sims/core/check.h"

namespace segnav::models::sac {
namespace {

TEST(Sac, SoftQTargetMatchesHandValues) {
  const auto y = soft_q_target(torch::tensor({1.0f, 0.5f}), torch::tensor({0.f, 1.f}), torch::tensor({2.f, 3.f}),
                               torch::tensor({1.5f, 4.f}), torch::tensor({-1.f, 0.5f}), 0.2, 0.99);
  // 1 + 0.99 (min(2, 1.5) - 0.2 x -1) = 2.683; a done transition keeps its reward only.
  EXPECT_NEAR(y[0].item<float>(), 2.683f, 1e-5);
  EXPECT_NEAR(y[1].item<float>(), 0.5f, 1e-6);
}

TEST(Sac, TemperatureLossAndItsGradientMatchHandValues) {
  auto log_alpha = torch::full({1}, std::log(0.5f)).requires_grad_(true);
  const auto loss = temperature_loss(log_alpha, torch::tensor({-1.f, -3.f}), -2.0);
  // -mean(log 0.5 x (-1 - 2), log 0.5 x (-3 - 2)) = 4 log 0.5
  EXPECT_NEAR(loss.item<float>(), 4 * std::log(0.5f), 1e-5);
  loss.backward();
  // d/d log alpha = -mean(log pi + target) = 4 > 0: entropy above target lowers alpha.
  EXPECT_NEAR(log_alpha.grad().item<float>(), 4.f, 1e-5);
}

TEST(Sac, ActorLossMatchesHandValues) {
  const auto loss = actor_loss(torch::tensor({1.f, 2.f}), torch::tensor({3.f, 0.f}), torch::tensor({-1.f, 1.f}), 0.1);
  // mean(0.1 x -1 - 1, 0.1 x 1 - 0) = (-1.1 + 0.1) / 2
  EXPECT_NEAR(loss.item<float>(), -0.5f, 1e-6);
}

TEST(Sac, PolyakUpdateMovesTargetsByTau) {
  torch::nn::Linear source(3, 2), target(3, 2);
  torch::NoGradGuard no_grad;
  for (auto& p : source->parameters()) p.fill_(1.f);
  for (auto& p : target->parameters()) p.fill_(0.f);
  polyak_update(*target, *source, 0.005);
  EXPECT_NEAR(target->weight[0][0].item<float>(), 0.005f, 1e-7);
  polyak_update(*target, *source, 0.005);
  EXPECT_NEAR(target->bias[1].item<float>(), 0.005f + 0.995f * 0.005f, 1e-7);
}

TEST(Sac, RandomShiftMovesEachWindowByOneClampedOffset) {
  torch::manual_seed(5);
  const int b = 64, t = 3, h = 16, w = 12, shift = 2;
  // Each pixel holds its own position, so the output says where it was read from.
  const auto position = (torch::arange(h).view({h, 1}) * w + torch::arange(w).view({1, w})).to(torch::kFloat);
  const auto frames = position.view({1, 1, h, w, 1}).expand({b, t, h, w, 2}).contiguous();
  EXPECT_TRUE(torch::equal(random_shift(frames, 0), frames));
  const auto out = random_shift(frames, shift);
  ASSERT_EQ(out.sizes(), frames.sizes());
  std::set<std::pair<int, int>> offsets;
  for (int k = 0; k < b; ++k) {
    const int centre = static_cast<int>(out[k][0][h / 2][w / 2][0].item<float>());
    const int dy = centre / w - h / 2, dx = centre % w - w / 2;
    ASSERT_LE(std::abs(dy), shift);
    ASSERT_LE(std::abs(dx), shift);
    offsets.insert({dy, dx});
    const auto rows = (torch::arange(h) + dy).clamp(0, h - 1), cols = (torch::arange(w) + dx).clamp(0, w - 1);
    const auto expected = (rows.view({h, 1}) * w + cols.view({1, w})).to(torch::kFloat);
    for (int f = 0; f < t; ++f)
      for (int c = 0; c < 2; ++c) ASSERT_TRUE(torch::equal(out[k][f].select(2, c), expected)) << k << " " << f;
  }
  EXPECT_GT(offsets.size(), 5u);  // 25 offsets are possible; one per window is drawn
}

TEST(Sac, WeightStandardisedConvNormalisesEachFilter) {
  torch::manual_seed(3);
  WSConv2d conv(3, 4, 3, 1, 1);
  {
    torch::NoGradGuard no_grad;
    conv->weight.mul_(7.f).add_(2.f);  // any scale and offset
  }
  const auto w = conv->standardized_weight().flatten(1);
  for (int o = 0; o < 4; ++o) {
    EXPECT_NEAR(w[o].mean().item<float>(), 0.f, 1e-5);
    EXPECT_NEAR(w[o].var(false).item<float>(), 1.f, 1e-3);
  }
  // The output is invariant to a filter's scale and offset, and equals a plain conv with w_hat.
  const auto x = torch::randn({2, 3, 8, 8});
  const auto y = conv->forward(x);
  {
    torch::NoGradGuard no_grad;
    conv->weight.mul_(0.25f).sub_(5.f);
  }
  EXPECT_TRUE(torch::allclose(conv->forward(x), y, 1e-4, 1e-4));
  EXPECT_TRUE(torch::allclose(torch::conv2d(x, conv->standardized_weight(), {}, 1, 1), y, 1e-4, 1e-4));
}

TEST(Sac, TanhGaussianLogProbabilityMatchesTheDirectFormula) {
  torch::manual_seed(5);
  SacModelConfig m;
  m.head_hidden = 8;
  SacActor actor(6, m);
  const auto f = torch::randn({5, 6});
  const auto [action, log_prob] = actor->sample(f, /*deterministic=*/true);
  const auto [mean, log_std] = actor->forward(f);
  // At u = mean: log N(mean; mean, std) - sum log(1 - tanh(mean)^2).
  const auto direct = (-log_std - 0.5 * std::log(2 * M_PI)).sum(1) - torch::log(1 - torch::tanh(mean).pow(2)).sum(1);
  EXPECT_TRUE(torch::allclose(log_prob, direct, 1e-4, 1e-4));
  EXPECT_TRUE(torch::allclose(action, torch::tanh(mean)));
  EXPECT_TRUE((log_std >= m.log_std_min).all().item<bool>() && (log_std <= m.log_std_max).all().item<bool>());
}

// A 2x2 frame whose pixels hold `value`, a sensor vector holding it too.
struct FakeStep {
  std::vector<std::uint8_t> frame;
  std::vector<float> sensors;
  ReplayStep step(bool start, bool end) const {
    ReplayStep s;
    s.frame = frame.data();
    s.sensors = sensors.data();
    s.action[0] = static_cast<float>(frame[0]);
    s.episode_start = start;
    s.episode_end = end;
    s.reward = sensors[0];
    return s;
  }
};
FakeStep fake(int value) { return {std::vector<std::uint8_t>(12, static_cast<std::uint8_t>(value)), {static_cast<float>(value)}}; }

// The window's values (the frames' pixel value) for a batch of one sampled step.
std::vector<int> window_of(const SacBatch& b) {
  std::vector<int> w;
  for (int k = 0; k < b.frames.size(1); ++k) w.push_back(b.frames[0][k][0][0][0].item<int>());
  return w;
}

TEST(SacReplay, WindowsFollowTheirStreamAndRepeatTheEpisodeStart) {
  ReplayBuffer replay(100, 64, 1, 3, 2, 2, 1, 0);
  // Stream 7: an episode 10, 11, 12 (ends there), then one of 20, 21; stream 8 interleaved: 50, 51.
  const int order[][3] = {{7, 10, 1}, {8, 50, 1}, {7, 11, 0}, {8, 51, 0}, {7, 12, 0}, {7, 20, 1}, {7, 21, 0}};
  for (const auto& [stream, value, start] : order) replay.add(stream, fake(value).step(start, value == 12));
  EXPECT_EQ(replay.size(), 7);
  // Complete: 10, 11, 50, 20 (their successors arrived) and 12 (it ended its episode).
  EXPECT_EQ(replay.samplable(), 5);
  const std::map<int, std::vector<int>> expected = {{10, {10, 10, 10, 11}},
                                                    {11, {10, 10, 11, 12}},
                                                    {12, {10, 11, 12, 12}},
                                                    {20, {20, 20, 20, 21}},
                                                    {50, {50, 50, 50, 51}}};
  std::set<int> seen;
  for (int i = 0; i < 200; ++i) {
    const auto b = replay.sample(1);
    const int value = static_cast<int>(b.actions[0][0].item<float>());
    ASSERT_TRUE(expected.count(value)) << value;
    EXPECT_EQ(window_of(b), expected.at(value)) << value;
    EXPECT_EQ(b.done[0].item<float>(), value == 12 ? 1.f : 0.f);
    EXPECT_EQ(b.reward[0].item<float>(), static_cast<float>(value));
    EXPECT_EQ(b.sensors[0][3][0].item<float>(), static_cast<float>(expected.at(value)[3]));
    seen.insert(value);
  }
  EXPECT_EQ(seen.size(), expected.size());
}

TEST(SacReplay, WrapsAroundDroppingTheOldestSteps) {
  ReplayBuffer replay(5, 64, 1, 3, 2, 2, 1, 0);
  for (int v = 0; v < 12; ++v) replay.add(1, fake(v).step(v == 0, false));
  EXPECT_EQ(replay.capacity(), 5);
  EXPECT_EQ(replay.size(), 5);
  EXPECT_EQ(replay.added(), 12);
  EXPECT_EQ(replay.samplable(), 4);  // 7..10; 11 waits for its successor
  for (int i = 0; i < 100; ++i) {
    const auto b = replay.sample(1);
    const int value = static_cast<int>(b.actions[0][0].item<float>());
    ASSERT_GE(value, 7);
    ASSERT_LE(value, 10);
    // Steps before the oldest held one are gone: the window repeats the oldest instead.
    std::vector<int> w;
    for (int k = value - 3; k <= value + 1; ++k) w.push_back(std::max(7, k));
    w.erase(w.begin());
    EXPECT_EQ(window_of(b), w) << value;
  }
}

TEST(SacReplay, AMemoryCapBelowOneBatchIsAClearError) {
  try {
    ReplayBuffer replay(100000, 1, 100, 4, 64, 64, 24, 0);
    FAIL() << "expected an error";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("fewer than one batch of 100"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("replay_memory_mb"), std::string::npos) << e.what();
  }
  // The cap bounds the capacity below the configured count.
  ReplayBuffer capped(100000, 8, 16, 4, 64, 64, 24, 0);
  EXPECT_LT(capped.capacity(), 100000);
  EXPECT_LE(static_cast<std::size_t>(capped.capacity()) * ReplayBuffer::step_bytes(64, 64, 24), 8u << 20);
}

TEST(SacReplay, ASavedReplayLoadsWithEveryWindowAndItsStreamsClosed) {
  ReplayBuffer replay(100, 64, 1, 3, 2, 2, 1, 0);
  const int order[][3] = {{7, 10, 1}, {8, 50, 1}, {7, 11, 0}, {8, 51, 0}, {7, 12, 0}};
  for (const auto& [stream, value, start] : order) replay.add(stream, fake(value).step(start, value == 12));
  const std::string file = ::testing::TempDir() + "/replay_roundtrip.bin";
  replay.save(file);
  ReplayBuffer loaded(100, 64, 1, 3, 2, 2, 1, 1);
  loaded.load(file);
  EXPECT_EQ(loaded.size(), replay.size());
  EXPECT_EQ(loaded.added(), replay.added());
  EXPECT_EQ(loaded.samplable(), replay.samplable());
  const std::map<int, std::vector<int>> expected = {{10, {10, 10, 10, 11}}, {11, {10, 10, 11, 12}},
                                                    {12, {10, 11, 12, 12}}, {50, {50, 50, 50, 51}}};
  for (int i = 0; i < 100; ++i) {
    const auto b = loaded.sample(1);
    const int value = static_cast<int>(b.actions[0][0].item<float>());
    ASSERT_TRUE(expected.count(value)) << value;
    EXPECT_EQ(window_of(b), expected.at(value)) << value;
  }
  // Stream 8's open step (51) stays open: the worker that fed it is gone, and a new client with
  // its id starts a stream of its own.
  loaded.add(8, fake(60).step(false, false));
  loaded.add(8, fake(61).step(false, false));
  bool saw60 = false;
  for (int i = 0; i < 200; ++i) {
    const auto b = loaded.sample(1);
    const int value = static_cast<int>(b.actions[0][0].item<float>());
    EXPECT_NE(value, 51);
    if (value == 60) {
      saw60 = true;
      EXPECT_EQ(window_of(b), (std::vector<int>{60, 60, 60, 61}));
    }
  }
  EXPECT_TRUE(saw60);
  ReplayBuffer other(100, 64, 1, 3, 4, 4, 1, 0);
  try {
    other.load(file);
    FAIL() << "expected an error";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("another geometry"), std::string::npos) << e.what();
  }
}

// A config small enough to train a few updates in seconds.
SacConfig tiny_config() {
  SacConfig c;
  c.model.base_channels = 4;
  c.model.groups = 2;
  c.model.temporal_channels = 8;
  c.model.sensor_hidden = 16;
  c.model.fusion_dim = 16;
  c.model.head_hidden = 16;
  c.task.camera.width = c.task.camera.height = 16;
  c.sac.batch_size = 8;
  c.sac.learning_starts = 64;
  c.sac.replay_capacity = 4000;
  c.train.envs_per_worker = 2;
  c.train.chunk_steps = 4;
  c.train.scenes = "train:4";
  c.train.evaluators = 0;
  c.train.workers = 2;
  c.train.updates = 60;
  c.train.push_every = 5;
  c.train.log_every = 5;
  c.train.checkpoint_every = 1000;
  c.train.timeout_s = 30;
  c.validate();
  return c;
}

// A random replay batch for `c`.
SacBatch random_batch(const SacConfig& c) {
  const int b = c.sac.batch_size, f = c.model.frame_stack;
  return {torch::randint(0, 255, {b, f + 1, c.task.camera.height, c.task.camera.width, 3}).to(torch::kUInt8),
          torch::randn({b, f + 1, c.sensor_size()}), torch::rand({b, 2}) * 2 - 1, torch::randn({b}), torch::zeros({b})};
}

TEST(SacUpdate, TheOptimisersStateSurvivesASaveAndALoad) {
  torch::manual_seed(0);
  const SacConfig c = tiny_config();
  SacLearner a(c, torch::kCPU);
  const auto batch = random_batch(c);
  for (int i = 0; i < 3; ++i) a.update(batch);
  const std::string file = ::testing::TempDir() + "/sac_optimizers.pt";
  a.save_optimizers(file);
  // The same parameters on three learners; b loads a's optimiser state, fresh does not.
  SacLearner b(c, torch::kCPU), fresh(c, torch::kCPU);
  for (SacLearner* l : {&b, &fresh}) {
    torch::NoGradGuard no_grad;
    const auto pa = a.model()->parameters(), pl = l->model()->parameters();
    for (std::size_t i = 0; i < pa.size(); ++i) pl[i].copy_(pa[i]);
    const auto ba = a.model()->buffers(), bl = l->model()->buffers();
    for (std::size_t i = 0; i < ba.size(); ++i) bl[i].copy_(ba[i]);
  }
  b.load_optimizers(file);
  const auto step = [&](SacLearner& l) {
    torch::manual_seed(1);
    return l.update(batch);
  };
  const auto sa = step(a), sb = step(b);
  step(fresh);
  EXPECT_DOUBLE_EQ(sa.critic_loss, sb.critic_loss);
  EXPECT_DOUBLE_EQ(sa.alpha, sb.alpha);
  const auto pa = a.model()->parameters(), pb = b.model()->parameters(), pf = fresh.model()->parameters();
  bool fresh_differs = false;
  for (std::size_t i = 0; i < pa.size(); ++i) {
    EXPECT_TRUE(torch::equal(pa[i], pb[i])) << i;
    fresh_differs |= !torch::equal(pa[i], pf[i]);
  }
  EXPECT_TRUE(fresh_differs) << "fresh optimisers step differently: the loaded state made the difference";
  std::ofstream(::testing::TempDir() + "/not_optimizers.pt") << "nothing";
  try {
    fresh.load_optimizers(::testing::TempDir() + "/not_optimizers.pt");
    FAIL() << "expected an error";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("not SAC's optimiser state"), std::string::npos) << e.what();
  }
}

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
  request.checkpoints = snapshots;
  request.scenes = "val:2";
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

// The pick on hand-made scores (the trained snapshots above all score SPL 0, which cannot tell a
// wrong pick from a right one).
TEST(SacSelection, ThePickIsTheHighestSplThenSrThenTheLaterSnapshot) {
  const auto scores = [](std::vector<std::pair<double, double>> spl_sr) {
    std::vector<SnapshotScore> out;
    for (const auto& [spl, sr] : spl_sr) {
      SnapshotScore s;
      s.spl = spl < 0 ? nlohmann::json{{"mean", nullptr}} : nlohmann::json{{"mean", spl}};
      s.success = nlohmann::json{{"mean", sr}};
      out.push_back(s);
    }
    return out;
  };
  EXPECT_EQ(best_snapshot(scores({{0.20, 0.9}, {0.50, 0.6}, {0.40, 0.8}})), 1u) << "SPL first";
  EXPECT_EQ(best_snapshot(scores({{0.50, 0.6}, {0.50, 0.7}, {0.30, 0.9}})), 1u) << "then SR";
  EXPECT_EQ(best_snapshot(scores({{0.50, 0.7}, {0.50, 0.7}, {0.10, 0.1}})), 1u) << "then the later one";
  EXPECT_EQ(best_snapshot(scores({{0.50, 0.7}, {0.50, 0.6}})), 0u) << "an earlier one with more SR stays";
  EXPECT_EQ(best_snapshot(scores({{-1, 0.0}, {0.05, 0.1}})), 1u) << "no SPL counts below any";
}

TEST(SacSelection, AFolderWithoutSnapshotsIsAClearError) {
  const auto empty = ::testing::TempDir() + "/sac_no_snapshots";
  std::filesystem::create_directories(empty);
  try {
    list_snapshots(empty);
    FAIL() << "no error";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("snapshot_every"), std::string::npos) << e.what();
  }
  EXPECT_THROW(list_snapshots(empty + "/missing"), Error);
}

}  // namespace
}  // namespace segnav::models::sac
