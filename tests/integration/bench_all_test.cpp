// `segnav bench all` as a user runs it: real child benchmark processes, one JSON document, and
// README's table written from that document between its markers.
#include <gtest/gtest.h>

#include <cstdio>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>

#include "tests/support/process.h"

namespace {

using segnav::test::run;
using segnav::test::segnav_binary;

std::string read(const std::filesystem::path& p) {
  std::ifstream in(p);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

class BenchAllTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir = std::filesystem::temp_directory_path() / ("segnav_bench_all_" + std::to_string(::getpid()));
    std::filesystem::create_directories(dir);
  }
  void TearDown() override { std::filesystem::remove_all(dir); }
  std::filesystem::path dir;
};

TEST_F(BenchAllTest, RunsTheChosenBenchmarksAndWritesTheirTableRowsIntoTheReadme) {
  int status = -1;
  const std::string out = run("'" + segnav_binary() + "' bench all --only geodesic --json", status);
  ASSERT_EQ(status, 0) << out;
  const auto document = nlohmann::json::parse(out);
  ASSERT_TRUE(document.contains("machine"));
  EXPECT_GT(document["machine"]["logical_cpus"].get<int>(), 0);
  ASSERT_EQ(document["benches"].size(), 1u);
  const auto& bench = document["benches"][0];
  EXPECT_EQ(bench["name"], "geodesic");
  EXPECT_EQ(bench["command"], "segnav bench env --envs 1 --steps 1000 --json");
  const auto& result = bench["result"];
  EXPECT_GT(result["geodesic_queries_per_s"].get<double>(), 0);
  EXPECT_GT(result["geodesic_queries_per_s_16_goals"].get<double>(), 0);
  EXPECT_GT(result["geodesic_queries_per_s_new_goal"].get<double>(), 0);
  // Both workloads of the environment bench ran; the follower's episodes end at the goal.
  ASSERT_EQ(result["runs"].size(), 2u);
  EXPECT_EQ(result["runs"][0]["agent"], "random");
  EXPECT_EQ(result["runs"][1]["agent"], "follower");
  EXPECT_GT(result["runs"][1]["episodes_finished"].get<int>(), 0);
  EXPECT_LT(result["runs"][1]["mean_episode_steps"].get<double>(), 64.0);
  EXPECT_FALSE(result.contains("machine"));  // once, at the top

  const auto saved = dir / "bench.json";
  std::ofstream(saved) << out;
  const auto readme = dir / "README.md";
  std::ofstream(readme) << "# x\n<!-- segnav bench all: begin -->\nstale\n<!-- segnav bench all: end -->\ntail\n";
  run("'" + segnav_binary() + "' bench all --from '" + saved.string() + "' --readme '" + readme.string() + "'", status);
  ASSERT_EQ(status, 0);
  const std::string text = read(readme);
  EXPECT_EQ(text.find("stale"), std::string::npos) << text;
  EXPECT_NE(text.find("| Geodesic distance queries"), std::string::npos) << text;
  EXPECT_NE(text.find("`segnav bench env --envs 1 --steps 1000 --json`"), std::string::npos) << text;
  EXPECT_NE(text.find("\ntail\n"), std::string::npos) << text;
}

TEST_F(BenchAllTest, ADocumentThatIsNotOneOrAReadmeWithoutMarkersIsRefusedWithTheReason) {
  const auto bad = dir / "bad.json";
  std::ofstream(bad) << "{\"runs\": []}";
  int status = 0;
  const std::string err = run("'" + segnav_binary() + "' bench all --from '" + bad.string() + "'", status, true);
  EXPECT_NE(status, 0);
  EXPECT_NE(err.find("not a 'segnav bench all' document"), std::string::npos) << err;

  const auto good = dir / "good.json";
  std::ofstream(good) << R"({"machine": {"cpu": "x", "logical_cpus": 2, "embree": {}}, "benches": []})";
  const auto readme = dir / "README.md";
  std::ofstream(readme) << "no markers here\n";
  run("'" + segnav_binary() + "' bench all --from '" + good.string() + "' --readme '" + readme.string() + "'", status);
  EXPECT_NE(status, 0);
  EXPECT_EQ(read(readme), "no markers here\n");
}

}  // namespace
