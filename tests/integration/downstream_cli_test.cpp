// The downstream 3D tasks from the command line, as real processes on the shipped SAC checkpoint:
// `segnav dataset downstream` then `segnav train downstream`; `segnav experiment embodiment --part
// downstream` writing all five rows into a README and keeping its finished runs, so that a second
// call trains nothing again, while a changed encoder file under the same name trains again; the
// test table measured once, through the encoder's test ledger; a choice measured on the selection
// split's data, which writes no page; bad input as one clear error.
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <string>

#include "tests/support/process.h"

namespace {

using segnav::test::run;
using segnav::test::segnav_binary;
namespace fs = std::filesystem;

const std::string kEncoder = std::string(SEGNAV_SOURCE_DIR) + "/models/checkpoints/sac_pointgoal.pt";
const std::string kReferenceEncoder = std::string(SEGNAV_SOURCE_DIR) + "/models/checkpoints/sac_pointgoal_drq.pt";

class DownstreamCliTest : public ::testing::Test {
 protected:
  std::string path(const std::string& name) const { return scratch_.path(name); }
  std::string text(const std::string& name) const { return scratch_.text(name); }
  segnav::test::ScratchFolder scratch_{"segnav_downstream_cli"};
};

TEST_F(DownstreamCliTest, ADatasetThenATrainingRunOnTheShippedEncoder) {
  int s = 0;
  for (const std::string split : {"train", "val"}) {
    const auto out = run(segnav_binary() + " dataset downstream --kind motion --scenes " + split + ":2 --count 8 --width 32 --height 32 --out " +
                             path("motion_" + split),
                         s, true);
    ASSERT_EQ(s, 0) << out;
  }
  const auto out = run(segnav_binary() + " train downstream --task scene_flow --init pretrained --encoder " + kEncoder +
                           " --train-data " + path("motion_train") + " --val-data " + path("motion_val") +
                           " --steps 6 --threads 1 --out " + path("flow.pt"),
                       s, true);
  ASSERT_EQ(s, 0) << out;
  EXPECT_NE(out.find("val epe_3d"), std::string::npos) << out;
  EXPECT_TRUE(fs::exists(path("flow.pt")));
  // The flow clips are not pose pairs: the error names the kind and how to make the right one.
  const auto wrong = run(segnav_binary() + " train downstream --task pose --encoder " + kEncoder + " --train-data " +
                             path("motion_train") + " --val-data " + path("motion_val") + " --steps 2",
                         s, true);
  EXPECT_EQ(WEXITSTATUS(s), 2) << wrong;
  EXPECT_NE(wrong.find("--kind pose"), std::string::npos) << wrong;
  // Every config key is a flag, with the config table's help and range; a given one overrides
  // the config file's value, and one out of range names its flag.
  const auto help = run(segnav_binary() + " train downstream --help", s, true);
  EXPECT_NE(help.find("samples per step [1, 4096]"), std::string::npos) << help;
  EXPECT_NE(help.find("--freeze-encoder"), std::string::npos) << help;
  std::ofstream(path("schedule.json")) << R"({"task": "scene_flow", "steps": 500, "batch": 4})";
  const auto overridden = run(segnav_binary() + " train downstream --config " + path("schedule.json") + " --encoder " +
                                  kEncoder + " --train-data " + path("motion_train") + " --val-data " +
                                  path("motion_val") + " --steps 2 --threads 1",
                              s, true);
  ASSERT_EQ(s, 0) << overridden;
  EXPECT_NE(overridden.find("after 2 steps"), std::string::npos) << "--steps over the file's 500: " << overridden;
}

TEST_F(DownstreamCliTest, RenderWritesTheFlowToASecondPose) {
  int s = 0;
  // A step forward and a roll of 10 degrees in the centre of the first room.
  const auto out = run(segnav_binary() + " render --width 32 --height 24 --flow-to 0,0,-0.2,0,0,10 --pose 0,0,0,0,0 --out " + path("render"),
                       s, true);
  ASSERT_EQ(s, 0) << out;
  for (const std::string file : {"rgb.png", "depth.png", "flow.flo", "flow.png", "scene_flow.pfm", "scene_flow.png"})
    EXPECT_TRUE(fs::exists(path("render/" + file))) << file << "\n" << out;
  EXPECT_EQ(fs::file_size(path("render/flow.flo")), 12u + 8u * 32u * 24u);
  EXPECT_EQ(text("render/scene_flow.pfm").rfind("PF\n32 24\n-1.0\n", 0), 0u);
}

TEST_F(DownstreamCliTest, TheExperimentWritesAllFiveTasksAndKeepsItsRuns) {
  std::ofstream(path("README.md")) << "# results\n<!-- segnav experiment embodiment downstream: begin -->\nold\n"
                                      "<!-- segnav experiment embodiment downstream: end -->\ntail\n";
  const std::string command = segnav_binary() + " experiment embodiment --part downstream --ckpt " + kEncoder +
                              " --seeds 1 --steps 3 --resolution 32 --pose-pairs 8 --val-pose-pairs 4 "
                              "--geometry-frames 8 --val-geometry-frames 4 --motion-clips 4 --val-motion-clips 4 "
                              "--threads 1 --data " + path("data") + " --runs " + path("runs") + " --out " + path("out") +
                              " --readme " + path("README.md");
  int s = 0;
  const auto first = run(command, s, true);
  ASSERT_EQ(s, 0) << first;
  const auto readme = text("README.md");
  for (const std::string task : {"| pose |", "| depth |", "| normal |", "| optical_flow |", "| scene_flow |"})
    EXPECT_NE(readme.find(task), std::string::npos) << task << "\n" << readme;
  EXPECT_EQ(readme.find("old"), std::string::npos);
  EXPECT_NE(readme.find("tail"), std::string::npos);
  EXPECT_NE(readme.find("this invocation trained 10 of them"), std::string::npos) << readme;
  const auto json = nlohmann::json::parse(text("out/embodiment_downstream.json"));
  EXPECT_EQ(json["runs"].size(), 10u);  // 5 tasks x 2 initialisations x 1 seed
  EXPECT_EQ(json["rows"].size(), 5u);
  // The same table paper-ready: one CSV line per cell, a LaTeX tabular row per task.
  const auto csv = text("out/embodiment_downstream.csv");
  EXPECT_NE(csv.find("\ntable,row,column,cell,mean,low,high\n"), std::string::npos) << csv;
  const auto latex = text("out/embodiment_downstream.tex");
  for (const std::string task : {"\npose & ", "\ndepth & ", "\nnormal & ", "\noptical\\_flow & ", "\nscene\\_flow & "})
    EXPECT_NE(latex.find(task), std::string::npos) << task << "\n" << latex;
  // Again: every run is kept, nothing is trained, the same numbers come out.
  const auto second = run(command, s, true);
  ASSERT_EQ(s, 0) << second;
  EXPECT_EQ(second.find("run: training "), std::string::npos) << second;
  EXPECT_NE(second.find("kept pose_scratch_seed0"), std::string::npos) << second;
  EXPECT_NE(text("README.md").find("this invocation trained 0 of them"), std::string::npos);
  const auto again = nlohmann::json::parse(text("out/embodiment_downstream.json"));
  EXPECT_EQ(again["rows"], json["rows"]);
  // A task that does not exist.
  const auto bad = run(segnav_binary() + " experiment embodiment --part downstream --tasks segmentation --readme ''", s, true);
  EXPECT_EQ(WEXITSTATUS(s), 2) << bad;
  EXPECT_NE(bad.find("unknown downstream task 'segmentation'"), std::string::npos) << bad;
}

TEST_F(DownstreamCliTest, TheTestTableIsMeasuredOnceAndTheRunCacheKeysOnTheEncodersContent) {
  // A copy of an encoder under a name of its own: its test ledger is a file beside it.
  fs::copy_file(kEncoder, path("encoder.pt"));
  std::ofstream(path("page.md")) << "<!-- segnav experiment embodiment downstream: begin -->\n"
                                    "<!-- segnav experiment embodiment downstream: end -->\n";
  const std::string command = segnav_binary() + " experiment embodiment --part downstream --ckpt " + path("encoder.pt") +
                              " --tasks pose --inits pretrained --seeds 2 --steps 2 --resolution 32 --pose-pairs 8 "
                              "--val-pose-pairs 4 --threads 1 --data " + path("data") + " --runs " + path("runs") +
                              " --out " + path("out") + " --readme " + path("page.md");
  int s = 0;
  const auto first = run(command + " --with-test", s, true);
  ASSERT_EQ(s, 0) << first;
  EXPECT_TRUE(fs::exists(path("data/pose_test/index.json")));
  const auto page = text("page.md");
  EXPECT_NE(page.find("**Table 3 on the test scenes' data**"), std::string::npos) << page;
  const auto record = nlohmann::json::parse(text("runs/pose_pretrained_seed1.json"));
  EXPECT_TRUE(record.contains("test_metric")) << record.dump();
  EXPECT_EQ(record["test_dataset"]["scenes"], "test");
  EXPECT_FALSE(record["key"]["datasets"].contains("test")) << "the test data does not change the run";
  EXPECT_EQ(record["key"]["datasets"]["train"]["count"], 8);
  EXPECT_FALSE(record["key"]["datasets"]["train"].contains("shards"));
  const auto json = nlohmann::json::parse(text("out/embodiment_downstream.json"));
  ASSERT_EQ(json["test_rows"].size(), 1u);
  EXPECT_EQ(json["test_rows"][0]["pretrained"][1], record["test_metric"]);
  // Two seeds: the interval is the mean ± t(0.975, 1) · std / sqrt(2).
  const auto& interval = json["rows"][0]["pretrained_interval"];
  const double a = json["rows"][0]["pretrained"][0], b = json["rows"][0]["pretrained"][1];
  EXPECT_NEAR(interval["mean"].get<double>(), (a + b) / 2, 1e-12);
  EXPECT_NEAR(interval["high"].get<double>() - interval["mean"].get<double>(), 12.706 * std::abs(a - b) / 2, 1e-9);
  // The test table is measured once: a second look is refused before anything runs, unless a reason is given.
  const auto again = run(command + " --with-test", s, true);
  EXPECT_EQ(WEXITSTATUS(s), 2) << again;
  EXPECT_NE(again.find("--again"), std::string::npos) << again;
  const auto ledger = nlohmann::json::parse(text("encoder.pt.test-ledger.json"))["records"];
  ASSERT_EQ(ledger.size(), 1u);
  EXPECT_EQ(ledger[0]["result"]["test_rows"], json["test_rows"]) << "the record keeps what test gave";
  // Without the test table the kept runs serve: nothing is trained.
  const auto kept = run(command, s, true);
  ASSERT_EQ(s, 0) << kept;
  EXPECT_NE(text("page.md").find("this invocation trained 0 of them"), std::string::npos) << kept;
  // Nor when only the flows' fields change: pose does not read them.
  std::ofstream(path("flows.json")) << R"({"flow_fusion": "early", "flow_steps": 5, "temporal_spatial_kernel": 3})";
  const auto flows = run(command + " --config " + path("flows.json"), s, true);
  ASSERT_EQ(s, 0) << flows;
  EXPECT_NE(text("page.md").find("this invocation trained 0 of them"), std::string::npos) << flows;
  // Another encoder's bytes under the same name: every run is trained again.
  fs::copy_file(kReferenceEncoder, path("encoder.pt"), fs::copy_options::overwrite_existing);
  const auto changed = run(command, s, true);
  ASSERT_EQ(s, 0) << changed;
  EXPECT_NE(text("page.md").find("this invocation trained 2 of them"), std::string::npos) << changed;
}

TEST_F(DownstreamCliTest, AChoiceIsMeasuredOnTheSelectionSplitAndWritesNoPage) {
  const std::string marked = "<!-- segnav experiment embodiment downstream: begin -->\n"
                             "<!-- segnav experiment embodiment downstream: end -->\n";
  std::ofstream(path("page.md")) << marked;
  const std::string command = segnav_binary() + " experiment embodiment --part downstream --ckpt " + kEncoder +
                              " --tasks scene_flow --inits pretrained --seeds 1 --steps 2 --resolution 32 "
                              "--motion-clips 4 --val-motion-clips 4 --threads 1 --data " + path("data") + " --runs " +
                              path("runs") + " --out " + path("out") + " --readme " + path("page.md");
  int s = 0;
  const auto chose = run(command + " --select-on val-select", s, true);
  ASSERT_EQ(s, 0) << chose;
  EXPECT_TRUE(fs::exists(path("data/motion_val-select/index.json")));
  EXPECT_FALSE(fs::exists(path("data/motion_val"))) << "val is not looked at";
  EXPECT_EQ(text("page.md"), marked) << "a choice is not reported";
  EXPECT_EQ(chose.find("the tables in"), std::string::npos) << chose;
  const auto json = nlohmann::json::parse(text("out/embodiment_downstream_select.json"));
  EXPECT_EQ(json["measured_on"], "val-select");
  const auto record = nlohmann::json::parse(text("runs/scene_flow_pretrained_seed0.json"));
  EXPECT_EQ(record["key"]["datasets"]["val"]["scenes"], "val-select");
  EXPECT_NE(text("out/embodiment_downstream_select.md").find("Table 3's choice on the selection split"), std::string::npos);
  // Only a selection split, and never with the test table.
  for (const std::string bad : {" --select-on val", " --select-on test", " --select-on val-select --with-test"}) {
    const auto refused = run(command + bad, s, true);
    EXPECT_EQ(WEXITSTATUS(s), 2) << bad << ": " << refused;
    EXPECT_NE(refused.find("--select-on"), std::string::npos) << refused;
  }
}

}  // namespace
