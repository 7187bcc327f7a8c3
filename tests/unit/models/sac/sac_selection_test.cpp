// SAC's snapshot selection: the pick on hand-made scores (the highest SPL, then SR, then the later
// snapshot), and a folder without snapshots.
#include "models/sac/sac_selection.h"

#include <gtest/gtest.h>

#include <filesystem>
#include <nlohmann/json.hpp>
#include <string>
#include <utility>
#include <vector>

#include "sims/core/check.h"

namespace segnav::models::sac {
namespace {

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
