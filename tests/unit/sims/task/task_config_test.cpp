#include "sims/task/task_config.h"

#include <gtest/gtest.h>

#include "sims/core/check.h"

namespace segnav::sim::task {
namespace {

std::string error_of(const nlohmann::json& j) {
  try {
    TaskConfig::from_json(j);
  } catch (const Error& e) {
    return e.what();
  }
  return "";
}

TEST(TaskConfig, DefaultsComeFromThePapers) {
  const auto g = TaskConfig::objectgoal();
  EXPECT_EQ(g.max_steps, 64);
  EXPECT_FLOAT_EQ(g.success_distance, 1.f);
  EXPECT_FLOAT_EQ(g.max_start_distance, 7.f);
  EXPECT_FLOAT_EQ(g.actions.forward_m, 0.25f);
  EXPECT_FLOAT_EQ(g.actions.turn_deg, 15.f);
  EXPECT_FLOAT_EQ(g.actions.look_deg, 30.f);
  EXPECT_EQ(TaskConfig::objectnav().max_steps, 500);
  EXPECT_TRUE(TaskConfig::objectnav().goal_visible_at_stop);
  EXPECT_FLOAT_EQ(TaskConfig::pointgoal().success_distance, 0.36f);
}

TEST(TaskConfig, JsonRoundTripAndOverrides) {
  const auto c = TaskConfig::from_json({{"task", "pointgoal"}, {"width", 96}, {"continuous", true}});
  EXPECT_EQ(c.kind, TaskKind::kPointGoal);
  EXPECT_EQ(c.camera.width, 96);
  EXPECT_TRUE(c.continuous);
  EXPECT_EQ(TaskConfig::from_json(c.to_json()).to_json(), c.to_json());
}

TEST(TaskConfig, BadConfigsNameTheField) {
  EXPECT_NE(error_of({{"widht", 64}}).find("task.widht: unknown key"), std::string::npos);
  EXPECT_NE(error_of({{"width", "big"}}).find("width must be an integer"), std::string::npos);
  EXPECT_NE(error_of({{"max_steps", 0}}).find("max_steps"), std::string::npos);
  EXPECT_NE(error_of({{"task", "flying"}}).find("unknown task 'flying'"), std::string::npos);
  EXPECT_NE(error_of({{"continuous", true}}).find("continuous"), std::string::npos);
  EXPECT_NE(error_of({{"hfov_deg", 200.0}}).find("hfov"), std::string::npos);
}

}  // namespace
}  // namespace segnav::sim::task
