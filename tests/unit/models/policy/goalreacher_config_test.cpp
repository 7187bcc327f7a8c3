// The GoalReacher's config: the shipped file loads and round-trips, and a misspelt key is an
// error that names it.
#include "models/policy/goalreacher_config.h"

#include <gtest/gtest.h>

#include <string>

#include "sims/core/check.h"

namespace segnav::models::policy {
namespace {

TEST(GoalReacherConfig, ShippedConfigLoadsAndUnknownKeysAreErrors) {
  const auto c = GoalReacherConfig::load(std::string(SEGNAV_SOURCE_DIR) + "/models/configs/goalreacher.json");
  EXPECT_EQ(c.model.num_actions, 4);
  EXPECT_EQ(GoalReacherConfig::from_json(c.to_json()).to_json(), c.to_json());
  try {
    GoalReacherConfig::from_json({{"model", {{"hiden_size", 3}}}});
    FAIL();
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("model.hiden_size"), std::string::npos) << e.what();
  }
}

}  // namespace
}  // namespace segnav::models::policy
