// The test ledger as a user meets it: `segnav eval` of a checkpoint on test scenes records the run
// beside the checkpoint, a second run is refused with exit status 2 until --again gives a reason,
// and a run off the test split leaves the ledger alone.
#include <gtest/gtest.h>

#include <filesystem>
#include <nlohmann/json.hpp>

#include "tests/support/process.h"

namespace {

using segnav::test::run;
using segnav::test::ScratchFolder;
using segnav::test::segnav_binary;
namespace fs = std::filesystem;

TEST(TestLedgerCli, EvalOnTestScenesIsRecordedOnceAndRefusedAfterUnlessAgain) {
  ScratchFolder dir("segnav_ledger_cli");
  fs::copy_file(fs::path(SEGNAV_SOURCE_DIR) / "models" / "checkpoints" / "goalreacher.pt", dir.path("g.pt"));
  int s = 0;
  for (const auto& [set, file] : {std::pair{"test:1", "test.json.gz"}, std::pair{"val:1", "val.json.gz"}}) {
    const auto out = run(segnav_binary() + " episodes generate --task objectgoal --scenes " + set + " --count 2 --out " +
                             dir.path(file), s, true);
    ASSERT_EQ(WEXITSTATUS(s), 0) << out;
  }
  const std::string eval = segnav_binary() + " eval --agent goalreacher --ckpt " + dir.path("g.pt") + " --envs 2 --threads 1 --json";
  auto out = run(eval + " --episodes " + dir.path("val.json.gz"), s, true);
  ASSERT_EQ(WEXITSTATUS(s), 0) << out;
  EXPECT_FALSE(fs::exists(dir.path("g.pt.test-ledger.json"))) << "val is not the test split";

  out = run(eval + " --episodes " + dir.path("test.json.gz"), s, true);
  ASSERT_EQ(WEXITSTATUS(s), 0) << out;
  auto ledger = nlohmann::json::parse(dir.text("g.pt.test-ledger.json"));
  ASSERT_EQ(ledger["records"].size(), 1u);
  const auto& record = ledger["records"][0];
  EXPECT_NE(record["command"].get<std::string>().find("segnav eval --agent goalreacher --ckpt " + dir.path("g.pt")),
            std::string::npos) << record.dump();
  EXPECT_EQ(record["result"]["episodes"], 2);
  EXPECT_TRUE(record["result"]["overall"].contains("success")) << record.dump();
  EXPECT_FALSE(record["commit"].get<std::string>().empty());

  out = run(eval + " --episodes " + dir.path("test.json.gz"), s, true);
  EXPECT_EQ(WEXITSTATUS(s), 2) << out;
  EXPECT_NE(out.find("was evaluated on the test split already"), std::string::npos) << out;
  EXPECT_EQ(out.find("episodes 2/2"), std::string::npos) << "refused before any episode ran";
  EXPECT_EQ(nlohmann::json::parse(dir.text("g.pt.test-ledger.json"))["records"].size(), 1u);

  out = run(eval + " --episodes " + dir.path("test.json.gz") + " --again 'a check of the ledger'", s, true);
  ASSERT_EQ(WEXITSTATUS(s), 0) << out;
  ledger = nlohmann::json::parse(dir.text("g.pt.test-ledger.json"));
  ASSERT_EQ(ledger["records"].size(), 2u);
  EXPECT_EQ(ledger["records"][1]["again"], "a check of the ledger");
  // An oracle has no checkpoint to record.
  out = run(segnav_binary() + " eval --agent spf --episodes " + dir.path("test.json.gz") + " --json", s, true);
  EXPECT_EQ(WEXITSTATUS(s), 0) << out;
}

}  // namespace
