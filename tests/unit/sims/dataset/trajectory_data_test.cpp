// Trajectory shards: a round trip keeps every field, and damaged or foreign files give errors
// that name the file and what is wrong.
#include <gtest/gtest.h>

#include <filesystem>
#include <functional>
#include <unistd.h>
#include <fstream>
#include <nlohmann/json.hpp>
#include <random>

#include "sims/core/check.h"
#include "sims/dataset/trajectory_data.h"
#include "tests/support/error_of.h"

namespace segnav::sim::dataset {
namespace {

namespace fs = std::filesystem;

Trajectory synthetic(int steps, int seed) {
  std::mt19937 rng(static_cast<unsigned>(seed));
  Trajectory t;
  t.scene_id = "apt_" + std::to_string(seed);
  t.episode_id = std::to_string(seed * 10);
  t.goal_category = 3 + seed % 5;
  t.width = 6;
  t.height = 4;
  t.num_actions = 4;
  t.success = seed % 2 == 0;
  t.spl = 0.25f * static_cast<float>(seed % 4);
  const std::size_t px = t.pixels();
  for (int s = 0; s < steps; ++s) {
    std::vector<std::uint8_t> rgb(px * 3), semantic(px);
    std::vector<float> depth(px);
    for (auto& v : rgb) v = static_cast<std::uint8_t>(rng());
    for (auto& v : semantic) v = static_cast<std::uint8_t>(rng() % 41);
    for (auto& v : depth) v = static_cast<float>(rng() % 10000) / 1000.f;  // whole millimetres
    std::vector<float> probs = {0.1f, 0.2f, 0.3f, 0.4f};
    t.add_step(rgb.data(), depth.data(), semantic.data(), static_cast<int>(rng() % 4), s == 0 ? -1 : s % 4, s,
               probs.data(), 0.5f * static_cast<float>(s), -0.01f * static_cast<float>(s));
  }
  return t;
}

std::string read_bytes(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
}
void write_bytes(const fs::path& p, const std::string& s) { std::ofstream(p, std::ios::binary) << s; }

using test::error_of;

class TrajectoryDataTest : public ::testing::Test {
 protected:
  void SetUp() override {
    root_ = fs::temp_directory_path() / ("segnav_traj_test_" + std::to_string(::getpid()));
    fs::remove_all(root_);
    for (int e = 0; e < 5; ++e) trajectories_.push_back(synthetic(1 + 3 * e, e));
    write_trajectory_dataset(trajectories_, (root_ / "good").string(), R"({"teacher": "spf"})", 2);
  }
  void TearDown() override { fs::remove_all(root_); }
  fs::path copy(const std::string& name) {
    fs::copy(root_ / "good", root_ / name, fs::copy_options::recursive);
    return root_ / name;
  }
  fs::path root_;
  std::vector<Trajectory> trajectories_;
};

TEST_F(TrajectoryDataTest, RoundTripKeepsEveryField) {
  const auto data = TrajectoryDataset::open((root_ / "good").string());
  ASSERT_EQ(data.trajectories.size(), trajectories_.size());
  EXPECT_EQ(data.width, 6);
  EXPECT_EQ(data.height, 4);
  EXPECT_EQ(data.num_actions, 4);
  EXPECT_EQ(nlohmann::json::parse(data.meta_json)["teacher"], "spf");
  EXPECT_EQ(data.total_steps(), 1 + 4 + 7 + 10 + 13);
  for (std::size_t i = 0; i < trajectories_.size(); ++i) {
    const auto &a = trajectories_[i], &b = data.trajectories[i];
    EXPECT_EQ(a.scene_id, b.scene_id);
    EXPECT_EQ(a.episode_id, b.episode_id);
    EXPECT_EQ(a.goal_category, b.goal_category);
    EXPECT_EQ(a.success, b.success);
    EXPECT_EQ(a.spl, b.spl);
    EXPECT_EQ(a.rgb, b.rgb);
    EXPECT_EQ(a.semantic, b.semantic);
    EXPECT_EQ(a.action, b.action);
    EXPECT_EQ(a.previous_action, b.previous_action);
    EXPECT_EQ(a.step, b.step);
    EXPECT_EQ(a.probs, b.probs);
    EXPECT_EQ(a.value, b.value);
    EXPECT_EQ(a.reward, b.reward);
    ASSERT_EQ(a.depth.size(), b.depth.size());
    for (std::size_t k = 0; k < a.depth.size(); ++k) EXPECT_NEAR(a.depth[k], b.depth[k], 5e-4f);
  }
  EXPECT_TRUE(fs::exists(root_ / "good" / "shard_00002.bin"));
  EXPECT_FALSE(fs::exists(root_ / "good" / "shard_00003.bin"));
}

TEST_F(TrajectoryDataTest, DamagedOrForeignFilesGiveErrorsNamingTheFile) {
  EXPECT_NE(error_of([&] { TrajectoryDataset::open((root_ / "missing").string()); }).find("index.json: no such file"),
            std::string::npos);

  const auto truncated = copy("truncated");
  auto bytes = read_bytes(truncated / "shard_00001.bin");
  write_bytes(truncated / "shard_00001.bin", bytes.substr(0, bytes.size() / 2));
  auto message = error_of([&] { TrajectoryDataset::open(truncated.string()); });
  EXPECT_NE(message.find("shard_00001.bin: truncated"), std::string::npos) << message;

  const auto corrupt = copy("corrupt");
  bytes = read_bytes(corrupt / "shard_00001.bin");
  for (std::size_t i = bytes.size() / 2; i < bytes.size() / 2 + 16; ++i) bytes[i] = static_cast<char>(~bytes[i]);
  write_bytes(corrupt / "shard_00001.bin", bytes);
  message = error_of([&] { TrajectoryDataset::open(corrupt.string()); });
  EXPECT_NE(message.find("shard_00001.bin: corrupt"), std::string::npos) << message;

  const auto foreign = copy("foreign");
  write_bytes(foreign / "shard_00000.bin", "SEGSHARD" + std::string(64, '\0'));
  message = error_of([&] { TrajectoryDataset::open(foreign.string()); });
  EXPECT_NE(message.find("shard_00000.bin: not a segnav trajectory shard"), std::string::npos) << message;

  const auto newer = copy("newer");
  bytes = read_bytes(newer / "shard_00000.bin");
  bytes[8] = 9;
  write_bytes(newer / "shard_00000.bin", bytes);
  message = error_of([&] { TrajectoryDataset::open(newer.string()); });
  EXPECT_NE(message.find("shard version 9 is not supported"), std::string::npos) << message;

  const auto miscounted = copy("miscounted");
  auto index = nlohmann::json::parse(read_bytes(miscounted / "index.json"));
  index["shards"][0]["episodes"] = 3;
  write_bytes(miscounted / "index.json", index.dump());
  message = error_of([&] { TrajectoryDataset::open(miscounted.string()); });
  EXPECT_NE(message.find("holds 2 episodes but index.json says 3"), std::string::npos) << message;

  const auto other = copy("other");
  index = nlohmann::json::parse(read_bytes(other / "index.json"));
  index["format"] = "segnav-seg";
  write_bytes(other / "index.json", index.dump());
  message = error_of([&] { TrajectoryDataset::open(other.string()); });
  EXPECT_NE(message.find("format 'segnav-seg' is not segnav-trajectories"), std::string::npos) << message;
}

}  // namespace
}  // namespace segnav::sim::dataset
