// The test ledger: test-split evaluations recorded per checkpoint, a second one refused unless a
// reason is given; a shipped file's ledger in its manifest entry (shown on its card), any other's
// beside it.
#include "models/core/test_ledger.h"

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>

#include "sims/core/check.h"

namespace segnav::models {
namespace {

namespace fs = std::filesystem;

std::string read(const fs::path& p) {
  std::ifstream in(p);
  return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
}

struct Folder {
  Folder() : path(fs::temp_directory_path() / ("segnav-ledger-" + std::to_string(::getpid()) + "-" + std::to_string(++count))) {
    fs::create_directories(path);
  }
  ~Folder() { fs::remove_all(path); }
  fs::path path;
  static inline int count = 0;
};

std::string error_of(const std::function<void()>& f) {
  try {
    f();
  } catch (const Error& e) {
    return e.what();
  }
  return "";
}

TEST(TestLedger, TestScenesAreTheGeneratedScenesOfTheTestSets) {
  EXPECT_TRUE(touches_test_split("test:2"));
  EXPECT_TRUE(touches_test_split("test-house-atypical:1"));
  EXPECT_FALSE(touches_test_split("val"));
  EXPECT_FALSE(touches_test_split("val-select"));
  EXPECT_FALSE(touches_test_split("train-house:3"));
  EXPECT_TRUE(touches_test_split("apt_200003"));
  EXPECT_TRUE(touches_test_split("scenes/house_200019_atypical.glb"));
  EXPECT_FALSE(touches_test_split("apt_200020"));  // past the 20 test seeds
  EXPECT_FALSE(touches_test_split("apt_100000"));
  std::vector<sim::task::Episode> episodes(2);
  episodes[0].scene_id = "apt_100001";
  episodes[1].scene_id = "apt_100002";
  EXPECT_FALSE(touches_test_split(episodes));
  episodes[1].scene_id = "house_200000";
  EXPECT_TRUE(touches_test_split(episodes));
}

TEST(TestLedger, ASecondTestEvaluationIsRefusedUnlessAReasonIsGiven) {
  Folder dir;
  const auto ckpt = (dir.path / "mine.pt").string();
  std::ofstream(ckpt) << "weights";
  EXPECT_EQ(test_ledger(ckpt), nlohmann::json::array());
  EXPECT_EQ(error_of([&] { check_test_evaluation({ckpt}, ""); }), "") << "never evaluated on test";
  record_test_evaluation({ckpt}, "segnav eval --ckpt mine.pt", "abc1234", {{"sr", 0.5}}, "");
  EXPECT_EQ(test_ledger_file(ckpt), ckpt + ".test-ledger.json");
  const auto records = test_ledger(ckpt);
  ASSERT_EQ(records.size(), 1u);
  EXPECT_EQ(records[0]["command"], "segnav eval --ckpt mine.pt");
  EXPECT_EQ(records[0]["commit"], "abc1234");
  EXPECT_EQ(records[0]["result"]["sr"], 0.5);
  EXPECT_EQ(records[0]["date"].get<std::string>().size(), 20u);  // 2026-12-24T08:00:00Z
  const auto refused = error_of([&] { check_test_evaluation({"", ckpt}, ""); });
  EXPECT_NE(refused.find("was evaluated on the test split already (1 record in " + ckpt + ".test-ledger.json"),
            std::string::npos) << refused;
  EXPECT_NE(refused.find("segnav eval --ckpt mine.pt"), std::string::npos) << refused;
  EXPECT_NE(refused.find("--again \"REASON\""), std::string::npos) << refused;
  EXPECT_EQ(error_of([&] { check_test_evaluation({ckpt}, "the renderer's shading changed"); }), "");
  record_test_evaluation({ckpt}, "segnav eval --ckpt mine.pt --again ...", "def5678", {{"sr", 0.55}},
                         "the renderer's shading changed");
  ASSERT_EQ(test_ledger(ckpt).size(), 2u);
  EXPECT_EQ(test_ledger(ckpt)[1]["again"], "the renderer's shading changed");
}

TEST(TestLedger, AShippedFilesLedgerIsItsManifestEntryAndItsCardShowsIt) {
  Folder dir;
  std::ofstream(dir.path / "ref.pt") << "weights";
  std::ofstream(dir.path / "ref.md") << "# ref.pt\n\nHow it was trained.\n";
  std::ofstream(dir.path / "manifest.json")
      << R"({"about": "files", "files": [{"file": "ref.pt", "role": "reference", "method": "m", "card": "ref.md", "floor_test": null}]})";
  const auto ckpt = (dir.path / "ref.pt").string();
  EXPECT_EQ(test_ledger_file(ckpt), (dir.path / "manifest.json").string());
  record_test_evaluation({ckpt}, "segnav eval --agent goalreacher --ckpt ref.pt", "abc1234", {{"sr", 0.9}}, "");
  EXPECT_FALSE(fs::exists(ckpt + ".test-ledger.json"));
  const auto manifest = read(dir.path / "manifest.json");
  // The entry keeps its key order, the ledger last.
  EXPECT_LT(manifest.find("\"file\""), manifest.find("\"role\""));
  EXPECT_LT(manifest.find("\"floor_test\""), manifest.find("\"test_ledger\""));
  ASSERT_EQ(test_ledger(ckpt).size(), 1u);
  const auto card = read(dir.path / "ref.md");
  EXPECT_EQ(card.rfind("# ref.pt\n\nHow it was trained.\n", 0), 0u) << "the card's text stays";
  EXPECT_NE(card.find("<!-- segnav test ledger: begin -->\n**Test ledger**"), std::string::npos) << card;
  EXPECT_NE(card.find(", commit abc1234: `segnav eval --agent goalreacher --ckpt ref.pt` → {\"sr\":0.9}\n"), std::string::npos)
      << card;
  // A second record rewrites the section, not the card.
  record_test_evaluation({ckpt}, "segnav eval again", "def5678", {{"sr", 0.91}}, "a new episode set");
  const auto again = read(dir.path / "ref.md");
  EXPECT_EQ(again.find("<!-- segnav test ledger: begin -->"), again.rfind("<!-- segnav test ledger: begin -->"));
  EXPECT_NE(again.find("(again: a new episode set)"), std::string::npos) << again;
  EXPECT_NE(again.find("commit abc1234"), std::string::npos);
}

}  // namespace
}  // namespace segnav::models
