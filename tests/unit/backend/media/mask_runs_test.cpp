// Predicted goal masks stored with each replayed step as run lengths.
#include "backend/media/mask_runs.h"

#include <gtest/gtest.h>

#include <random>

#include "sims/core/check.h"

namespace segnav::backend::media {
namespace {

TEST(MaskRuns, RunLengthsStartWithTheUnsetRunAndRoundTrip) {
  EXPECT_EQ(mask_to_runs({1, 1, 0, 0, 0, 1}), nlohmann::json::parse("[0, 2, 3, 1]"));
  EXPECT_EQ(mask_to_runs({0, 0, 0}), nlohmann::json::parse("[3]"));
  EXPECT_EQ(mask_to_runs({}), nlohmann::json::parse("[0]"));
  EXPECT_EQ(mask_from_runs(nlohmann::json::parse("[0, 2, 3, 1]"), 6), (std::vector<std::uint8_t>{1, 1, 0, 0, 0, 1}));
  std::mt19937 rng(3);
  std::vector<std::uint8_t> mask(64 * 64);
  for (auto& m : mask) m = rng() % 7 == 0 ? 255 : 0;  // any non-zero value is set
  const auto back = mask_from_runs(mask_to_runs(mask), mask.size());
  for (std::size_t i = 0; i < mask.size(); ++i) ASSERT_EQ(back[i], mask[i] != 0) << i;
}

TEST(MaskRuns, RunsThatDoNotCoverTheMaskAreRefused) {
  EXPECT_THROW(mask_from_runs(nlohmann::json::parse("[2, 3]"), 6), Error);
  EXPECT_THROW(mask_from_runs(nlohmann::json::parse("[4, 3]"), 6), Error);
  EXPECT_THROW(mask_from_runs(nlohmann::json::parse("[-1, 7]"), 6), Error);
  EXPECT_THROW(mask_from_runs(nlohmann::json::parse("{}"), 6), Error);
}

}  // namespace
}  // namespace segnav::backend::media
