#include "models/core/seed_statistics.h"

#include <gtest/gtest.h>

#include <cmath>

#include "sims/core/check.h"

namespace {

using segnav::models::paired_seed_difference;
using segnav::models::seed_interval;
using segnav::models::student_t_975;

TEST(SeedStatistics, FiveRunsGiveTheTIntervalByHand) {
  // mean 3, std sqrt(10 / 4) = 1.58114, half width 2.776 * sqrt(1 / 2) = 1.962929.
  const auto s = seed_interval({1, 2, 3, 4, 5});
  EXPECT_EQ(s.runs, 5);
  EXPECT_DOUBLE_EQ(s.mean, 3.0);
  EXPECT_NEAR(s.std, 1.58114, 1e-5);
  EXPECT_NEAR(s.low, 3.0 - 1.962929, 1e-5);
  EXPECT_NEAR(s.high, 3.0 + 1.962929, 1e-5);
}

TEST(SeedStatistics, OneRunHasNoWidthAndTheTableStepsDownToTheNormal) {
  const auto one = seed_interval({0.25});
  EXPECT_EQ(one.runs, 1);
  EXPECT_DOUBLE_EQ(one.low, 0.25);
  EXPECT_DOUBLE_EQ(one.high, 0.25);
  EXPECT_EQ(seed_interval({}).runs, 0);
  EXPECT_DOUBLE_EQ(student_t_975(1), 12.706);
  EXPECT_DOUBLE_EQ(student_t_975(4), 2.776);
  EXPECT_DOUBLE_EQ(student_t_975(30), 2.042);
  EXPECT_DOUBLE_EQ(student_t_975(1000), 1.960);
  EXPECT_THROW(student_t_975(0), segnav::Error);
}

TEST(SeedStatistics, ThePairedDifferenceIsOverTheSeedsBothHave) {
  // b − a = {1, 2, 0}: mean 1, std 1, half width 4.303 / sqrt(3) = 2.48434; a's fourth seed has no pair.
  const auto d = paired_seed_difference({1, 2, 3, 10}, {2, 4, 3});
  EXPECT_EQ(d.runs, 3);
  EXPECT_DOUBLE_EQ(d.mean, 1.0);
  EXPECT_NEAR(d.std, 1.0, 1e-12);
  EXPECT_NEAR(d.low, 1.0 - 2.48434, 1e-5);
  EXPECT_NEAR(d.high, 1.0 + 2.48434, 1e-5);
  // Pairing removes what the seeds share: the unpaired spread of each side is 10x the difference's.
  const auto shared = paired_seed_difference({0, 10, 20}, {1, 11.2, 20.9});
  EXPECT_GT(shared.low, 0.0);
  EXPECT_LT(seed_interval({0, 10, 20}).low, 0.0);
}

}  // namespace
