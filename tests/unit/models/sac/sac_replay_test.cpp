// SAC's replay buffer: windows that follow their stream and repeat the episode start, wrap-around,
// the memory cap, and a saved replay loading with its streams closed.
#include "models/sac/sac_replay.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cstdint>
#include <map>
#include <set>
#include <string>
#include <vector>

#include "sims/core/check.h"

namespace segnav::models::sac {
namespace {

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

}  // namespace
}  // namespace segnav::models::sac
