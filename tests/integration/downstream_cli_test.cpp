// The downstream 3D tasks from the command line, as real processes on the shipped SAC checkpoint:
// `segnav dataset downstream` then `segnav train downstream`; `segnav experiment embodiment --part
// downstream` writing all five rows into a README and keeping its finished runs, so that a second
// call trains nothing again; bad input as one clear error.
#include <gtest/gtest.h>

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

}  // namespace
