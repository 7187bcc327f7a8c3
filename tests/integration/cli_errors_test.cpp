// Bad input on the command line, as a user gives it: a missing file, a folder where a file
// belongs, a file of the wrong kind, an output place that cannot be created. Each ends the real
// segnav process with exit status 2 and one "error:" line naming the input, never a crash.
#include <gtest/gtest.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include "tests/support/process.h"

namespace {

using segnav::test::run;
using segnav::test::segnav_binary;
namespace fs = std::filesystem;

struct Case {
  std::string args, names;  // the command's arguments, and the input its error must name
};

class CliErrorsTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    episodes_ = (fs::temp_directory_path() / ("segnav_cli_errors_" + std::to_string(::getpid()) + ".json.gz")).string();
    int status = 0;
    run(segnav_binary() + " episodes generate --task objectgoal --scenes train:1 --count 2 --out " + episodes_, status);
    ASSERT_EQ(WEXITSTATUS(status), 0) << "could not make the episode file";
    // A GoalReacher config that asks for the layout-guided teacher (GoalReacher has no layout prior).
    layout_teacher_config_ = (fs::temp_directory_path() / ("segnav_cli_layout_teacher_" + std::to_string(::getpid()) + ".json")).string();
    std::ofstream(layout_teacher_config_) << R"({"train": {"teacher": "layout_explorer"}})";
  }
  static void TearDownTestSuite() {
    fs::remove(episodes_);
    fs::remove(layout_teacher_config_);
  }
  static std::string episodes_, layout_teacher_config_;
};
std::string CliErrorsTest::episodes_, CliErrorsTest::layout_teacher_config_;

TEST_F(CliErrorsTest, EveryBadInputEndsWithOneErrorLineAndStatusTwo) {
  const std::string source = SEGNAV_SOURCE_DIR;
  const std::vector<Case> cases = {
      {"eval --agent random --episodes /no/such/episodes.json.gz", "/no/such/episodes.json.gz"},
      {"eval --agent random --episodes " + fs::temp_directory_path().string(), fs::temp_directory_path().string()},
      {"eval --agent segdt --ckpt " + source + "/models/checkpoints/segmenter.pt --episodes " + episodes_, "segmenter.pt"},
      {"eval --agent goalreacher --ckpt " + source + "/README.md --episodes " + episodes_, "README.md"},
      {"episodes generate --task objectgoal --scenes train:1 --count 1 --out /proc/segnav_no_dir/e.json.gz",
       "/proc/segnav_no_dir"},
      {"eval --agent lstde --ckpt " + source + "/models/checkpoints/goalreacher.pt --episodes " + episodes_, "lstde"},
      {"eval --agent lstde --ckpt " + source + "/models/checkpoints/goalreacher.pt --navigate fact --episodes " +
           episodes_, "fact"},
      {"eval --agent lstde --ckpt X --detections predicted --episodes " + episodes_, "--segmenter"},
      {"eval --agent lstde --ckpt X --stde --stde-form tde --episodes " + episodes_, "'tde'"},
      {"experiment lstde --setting-iii a.pt --stde-forms paper tde --readme ''", "'tde'"},
      {"train lstde --config " + source + "/README.md", "README.md"},
      {"render --flow-to 1,2,3", "--flow-to '1,2,3'"},
      {"dataset downstream --kind nope --scenes train:1 --count 1 --out /tmp/segnav_no_dataset", "'nope'"},
      {"experiment lstde --setting-i a.pt --setting-ii b.pt --setting-ii c.pt --readme ''", "setting II"},
      {"eval --agent spf --cue-min-lift 3 --episodes " + episodes_, "--cue-min-lift"},
      {"eval --agent spf --stop-confidence 0.5 --episodes " + episodes_, "--stop-confidence"},
      {"eval --agent goalreacher --ckpt X --stop-confidence 1.5 --episodes " + episodes_, "--stop-confidence"},
      {"experiment segdt --stop-confidence -0.5 --readme ''", "--stop-confidence"},
      {"experiment world --count 0 --page ''", "--count must be in [1, 100000]"},
      {"experiment lstde --setting-iii a.pt --epsilons 1 x --readme ''", "--epsilons: 'x' is not a number"},
      {"experiment embodiment --part downstream --resolution 16 --readme ''", "--resolution must be in [32, 512]"},
      {"train goalreacher --config " + layout_teacher_config_ + " --out " + (fs::temp_directory_path() / "segnav_cli_no_run").string(),
       "needs a layout prior"},
      {"train goalreacher --threads 0 --config x.json", "--threads must be in [1, 256], got 0"},
      {"train segdt --max-steps x --config x.json", "--max-steps: 'x' is not an integer"},
      {"train downstream --batch 0", "--batch must be in [1, 4096], got 0"},
      {"eval --agent layout-explorer --cue-min-lift 1 --episodes " + episodes_, "--cue-min-lift"},
      {"eval --agent layout-explorer --ckpt " + source + "/models/checkpoints/goalreacher.pt --episodes " + episodes_,
       "lstde"},
      {"eval compare /no/such/a.json " + source + "/README.md", "/no/such/a.json"},
      {"eval compare " + source + "/README.md " + source + "/README.md", "not valid JSON"},
      {"eval compare " + layout_teacher_config_ + " " + layout_teacher_config_, "\"episodes\" list"},
  };
  for (const auto& c : cases) {
    int status = 0;
    const auto out = run(segnav_binary() + " " + c.args, status, true);
    ASSERT_TRUE(WIFEXITED(status)) << c.args << ": killed by a signal\n" << out;
    EXPECT_EQ(WEXITSTATUS(status), 2) << c.args << "\n" << out;
    const auto line = out.rfind("error: ");
    ASSERT_NE(line, std::string::npos) << c.args << "\n" << out;
    const auto message = out.substr(line, out.find('\n', line) - line);
    EXPECT_NE(message.find(c.names), std::string::npos) << c.args << ": " << message;
    EXPECT_EQ(out.find("terminate called"), std::string::npos) << c.args << "\n" << out;
  }
  // The positive control: the same command on good input succeeds.
  int status = 0;
  run(segnav_binary() + " eval --agent random --episodes " + episodes_, status);
  EXPECT_EQ(WEXITSTATUS(status), 0);
}

}  // namespace
