// Distributed SAC as real processes: `segnav train sac --workers 2 --evaluators 1` starts its own
// worker and evaluator processes over a TCPStore and Gloo links on 127.0.0.1. A worker killed with
// SIGKILL mid-run is logged as lost and the learner finishes its updates with the other worker;
// the evaluator's episodes reach the learner; the exported policy runs Table 2's evaluation.
#include <gtest/gtest.h>
#include <signal.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <random>
#include <regex>
#include <string>

#include "tests/support/process.h"

namespace {

using segnav::test::run;
using segnav::test::segnav_binary;
namespace fs = std::filesystem;

class SacProcessesTest : public ::testing::Test {
 protected:
  std::string path(const std::string& name) const { return scratch_.path(name); }
  std::string text(const std::string& name) const { return scratch_.text(name); }
  // A config that trains a few hundred updates of a tiny network in seconds.
  std::string tiny_config(long long updates) const {
    const nlohmann::json c = {
        {"model", {{"base_channels", 4}, {"groups", 2}, {"temporal_channels", 8}, {"sensor_hidden", 16},
                   {"fusion_dim", 16}, {"head_hidden", 16}}},
        {"sac", {{"batch_size", 8}, {"learning_starts", 64}, {"replay_capacity", 20000}}},
        {"train", {{"envs_per_worker", 2}, {"chunk_steps", 4}, {"scenes", "train:4"}, {"eval_scenes", "val:2"},
                   {"eval_episodes_per_scene", 2}, {"updates", updates}, {"push_every", 5}, {"log_every", 10},
                   {"timeout_s", 20}}},
        {"task", {{"width", 16}, {"height", 16}, {"max_steps", 40}}}};
    std::ofstream(path("sac.json")) << c.dump();
    return path("sac.json");
  }
  segnav::test::ScratchFolder scratch_{"segnav_sac"};
};

TEST_F(SacProcessesTest, AKilledWorkerIsLoggedAndTheLearnerFinishesWithTheOther) {
  const auto config = tiny_config(1200);
  FILE* learner = segnav::test::start_until_ready(
      segnav_binary() + " train sac --config " + config + " --workers 2 --evaluators 1 --threads 1 --out " +
          path("run"),
      path("out.json"), path("err.txt"), "joined (pid", std::chrono::seconds(90));
  ASSERT_NE(learner, nullptr);
  // Wait for both workers (client ids are handed out in the order they reach the store).
  std::vector<std::pair<int, int>> workers;  // (client id, pid)
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(90);
  while (workers.size() < 2 && std::chrono::steady_clock::now() < deadline) {
    workers.clear();
    const std::string err = text("err.txt");
    const std::regex joined("worker ([0-9]+) joined \\(pid ([0-9]+)\\)");
    for (auto it = std::sregex_iterator(err.begin(), err.end(), joined); it != std::sregex_iterator(); ++it)
      workers.push_back({std::stoi((*it)[1]), std::stoi((*it)[2])});
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
  }
  ASSERT_EQ(workers.size(), 2u) << text("err.txt");
  const int killed = workers[1].first;
  // Let it deliver and learn a little, then kill it: once the learner reports its first learning
  // progress, the warm-up replay holds both workers' transitions.
  const auto learning = std::chrono::steady_clock::now() + std::chrono::seconds(90);
  while (text("err.txt").find("\nlearning ") == std::string::npos && std::chrono::steady_clock::now() < learning)
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
  ASSERT_NE(text("err.txt").find("\nlearning "), std::string::npos) << text("err.txt");
  ASSERT_EQ(::kill(workers[1].second, SIGKILL), 0);
  const int status = pclose(learner);
  const std::string log = text("err.txt");
  ASSERT_TRUE(WIFEXITED(status) && WEXITSTATUS(status) == 0) << log;
  EXPECT_NE(log.find("worker " + std::to_string(killed) + " lost"), std::string::npos) << log;
  const auto result = nlohmann::json::parse(text("out.json"));
  EXPECT_EQ(result["last"]["updates"], 1200) << result.dump();
  int lost = 0, left = 0, evaluators = 0;
  for (const auto& c : result["clients"]) {
    if (c["role"] == "evaluator") {
      ++evaluators;
      EXPECT_GT(c["episodes"].get<int>(), 0) << c.dump();
      continue;
    }
    if (c["id"] == killed) {
      ++lost;
      EXPECT_FALSE(c["said_goodbye"].get<bool>());
      EXPECT_NE(c["lost"].get<std::string>(), "");
    } else {
      ++left;
      EXPECT_TRUE(c["said_goodbye"].get<bool>()) << c.dump();
      EXPECT_EQ(c["gaps"], 0);
      EXPECT_EQ(c["duplicates"], 0);
    }
  }
  EXPECT_EQ(lost, 1);
  EXPECT_EQ(left, 1);
  EXPECT_EQ(evaluators, 1);
  EXPECT_GT(result["last"]["eval_episodes"].get<int>(), 0);
  EXPECT_TRUE(fs::exists(path("run/latest.pt")));

  // The learner's checkpoint exports to a policy and an encoder, and the policy runs Table 2.
  int s = 0;
  auto out = run(segnav_binary() + " export sac --ckpt " + path("run/latest.pt") + " --out " + path("policy.pt") +
                     " --encoder " + path("encoder.pt"),
                 s, true);
  ASSERT_EQ(WEXITSTATUS(s), 0) << out;
  out = run(segnav_binary() + " experiment embodiment --part navigation --ckpt " + path("policy.pt") +
                " --scenes val:2 --episodes-per-scene 2 --readme '' --out " + path("exp"),
            s, true);
  ASSERT_EQ(WEXITSTATUS(s), 0) << out;
  // `segnav eval --agent sac` runs it on any PointGoal file, naming the privileged waypoints.
  out = run(segnav_binary() + " episodes generate --task pointgoal --scenes val:1 --count 2 --out " + path("pg.json.gz"), s, true);
  ASSERT_EQ(WEXITSTATUS(s), 0) << out;
  out = run(segnav_binary() + " eval --agent sac --ckpt " + path("policy.pt") + " --episodes " + path("pg.json.gz") +
                " --envs 2 --threads 1 --json 2>/dev/null", s);
  ASSERT_EQ(WEXITSTATUS(s), 0) << out;
  const auto evaluated = nlohmann::json::parse(out);
  EXPECT_EQ(evaluated["agent"], "sac[10 waypoints]");
  EXPECT_EQ(evaluated["episodes"].size(), 2u) << evaluated.dump();
  out = run(segnav_binary() + " episodes generate --task objectgoal --scenes val:1 --count 1 --out " + path("og.json.gz"), s, true);
  out = run(segnav_binary() + " eval --agent sac --ckpt " + path("policy.pt") + " --episodes " + path("og.json.gz"), s, true);
  EXPECT_EQ(WEXITSTATUS(s), 2) << out;
  EXPECT_NE(out.find("SAC navigates to points"), std::string::npos) << out;
  const auto table = nlohmann::json::parse(text("exp/embodiment_navigation.json"));
  EXPECT_EQ(table["episodes"], 4);
  EXPECT_EQ(table["per_scene"].size(), 2u);
  EXPECT_EQ(table["privileged"], nlohmann::json::array({"waypoints"}));
  // The paper-ready table names the privileged input and the command that made it.
  const auto latex = text("exp/embodiment_navigation.tex");
  EXPECT_NE(latex.find("\\caption{Table 2, PointGoal navigation, SAC [10 waypoints]. A cell"), std::string::npos) << latex;
  EXPECT_NE(latex.find("Made by \\texttt{segnav experiment embodiment --part navigation --ckpt "), std::string::npos) << latex;
  EXPECT_NE(latex.find("\\toprule\n\\# & scene & episodes & SR & SPL & SoftSPL & the paper's SPL (scene k) \\\\"),
            std::string::npos) << latex;
  EXPECT_EQ(text("exp/embodiment_navigation.csv").rfind("# Made by `segnav experiment embodiment --part navigation", 0), 0u);
}

// With its only worker killed, the learner does not go on training on a replay nobody fills: it
// stops with an error that names the worker.
TEST_F(SacProcessesTest, ALearnerWhoseWorkersAreAllGoneStopsWithAnErrorNamingThem) {
  const auto config = tiny_config(1000000);
  FILE* learner = segnav::test::start_until_ready(
      segnav_binary() + " train sac --config " + config + " --workers 1 --evaluators 0 --threads 1 --out " + path("run"),
      path("out.json"), path("err.txt"), "joined (pid", std::chrono::seconds(90));
  ASSERT_NE(learner, nullptr);
  std::smatch joined;
  const std::string err = text("err.txt");
  ASSERT_TRUE(std::regex_search(err, joined, std::regex("worker ([0-9]+) joined \\(pid ([0-9]+)\\)"))) << err;
  ASSERT_EQ(::kill(std::stoi(joined[2]), SIGKILL), 0);
  const int status = pclose(learner);
  const std::string log = text("err.txt");
  EXPECT_TRUE(WIFEXITED(status) && WEXITSTATUS(status) == 2) << log;
  EXPECT_NE(log.find("every rollout worker is gone (worker " + joined[1].str() + " (pid " + joined[2].str() + ") lost: "),
            std::string::npos) << log;
}

// Table 2 without --ckpt evaluates the reference policy, not the weaker first file.
TEST_F(SacProcessesTest, TableTwoDefaultsToTheReferencePolicyAndComparesByWhatEachReads) {
  int s = 0;
  const auto out = run("cd " + std::string(SEGNAV_SOURCE_DIR) + " && " + segnav_binary() +
                           " experiment embodiment --part navigation --scenes val:1 --episodes-per-scene 2 --threads 1 "
                           "--compare models/checkpoints/sac_pointgoal_no_waypoints.pt --readme '' --out " + path("exp"),
                       s, true);
  ASSERT_EQ(WEXITSTATUS(s), 0) << out;
  const auto table = nlohmann::json::parse(text("exp/embodiment_navigation.json"));
  EXPECT_EQ(table["checkpoint"], "models/checkpoints/sac_pointgoal_drq.pt");
  EXPECT_EQ(table["privileged"], nlohmann::json::array({"waypoints"}));
  // The policy without waypoints ran the same two episodes, and reads nothing privileged.
  ASSERT_EQ(table["compared"].size(), 1u);
  const auto& other = table["compared"][0];
  EXPECT_EQ(other["agent"], "SAC");
  EXPECT_EQ(other["privileged"], nlohmann::json::array());
  EXPECT_EQ(other["success"]["episodes"], 2);
  EXPECT_EQ(other["minus_first"]["success"]["b_minus_a"]["episodes"], 2) << other.dump();
  const auto md = text("exp/embodiment_navigation.md");
  EXPECT_NE(md.find("| SAC [10 waypoints] | `models/checkpoints/sac_pointgoal_drq.pt` | RGB, velocity, point goal, the "
                    "shortest path's next 10 waypoints |"),
            std::string::npos)
      << md;
  EXPECT_NE(md.find("| SAC | `models/checkpoints/sac_pointgoal_no_waypoints.pt` | RGB, velocity, point goal |"),
            std::string::npos)
      << md;
}

TEST_F(SacProcessesTest, BadInputIsAClearError) {
  int s = 0;
  auto out = run(segnav_binary() + " train sac --role worker", s, true);
  EXPECT_EQ(WEXITSTATUS(s), 2) << out;
  EXPECT_NE(out.find("--master-port"), std::string::npos) << out;
  out = run(segnav_binary() + " train sac --role helper --config x.json", s, true);
  EXPECT_EQ(WEXITSTATUS(s), 2) << out;
  EXPECT_NE(out.find("learner, worker or evaluator"), std::string::npos) << out;
  // A replay cap that cannot hold one batch.
  std::ofstream(path("small.json")) << R"({"sac": {"replay_memory_mb": 1, "batch_size": 256, "learning_starts": 256}})";
  out = run(segnav_binary() + " train sac --config " + path("small.json") + " --workers 0 --evaluators 0", s, true);
  EXPECT_EQ(WEXITSTATUS(s), 2) << out;
  EXPECT_NE(out.find("fewer than one batch"), std::string::npos) << out;
  // A task SAC cannot drive.
  std::ofstream(path("discrete.json")) << R"({"task": {"continuous": false}})";
  out = run(segnav_binary() + " train sac --config " + path("discrete.json"), s, true);
  EXPECT_EQ(WEXITSTATUS(s), 2) << out;
  EXPECT_NE(out.find("continuous"), std::string::npos) << out;
  out = run(segnav_binary() + " experiment embodiment --part tables --ckpt x.pt --readme ''", s, true);
  EXPECT_EQ(WEXITSTATUS(s), 2) << out;
  EXPECT_NE(out.find("--part: 'tables' is none of navigation, downstream"), std::string::npos) << out;
}

}  // namespace
