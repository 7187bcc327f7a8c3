// Training L-sTDE: a shipped checkpoint's teacher is the one it was trained with, and the frontier
// teacher labels the DAgger steps while PPO's rollouts skip it.
#include "models/lstde/lstde_training.h"

#include <gtest/gtest.h>

#include <algorithm>

#include "sims/scene/categories.h"
#include "tests/unit/models/lstde/lstde_test_support.h"

namespace segnav::models::lstde {
namespace {

using test::shipped_config;
using test::tiny_model;

// Each shipped checkpoint names its teacher, and the experiment's teacher row is built from it: the
// exploring oracle for lstde.pt; the layout-guided oracle where the config names it, with the
// checkpoint's own prior, whose cues for a toilet are bathroom furniture.
TEST(Lstde, TheTeacherOfACheckpointIsTheOneItWasTrainedWith) {
  EXPECT_EQ(make_teacher_agent(shipped_config("lstde.pt"), 1)->name(), "explorer");
  auto layout = shipped_config("lstde.pt");
  layout.train.teacher = "layout_explorer";
  EXPECT_EQ(make_teacher_agent(layout, 1)->name(), "layout-explorer");
  const auto cues = layout.teacher_cues();
  const auto& toilet = cues.at(sim::category::kToilet);
  for (auto c : {sim::category::kTowel, sim::category::kShower}) EXPECT_GT(toilet.at(c), 2.f) << int(c);
  for (auto c : {sim::category::kWall, sim::category::kFloor, sim::category::kDoor}) EXPECT_EQ(toilet.at(c), 0.f) << int(c);
}

// train.teacher "frontier_explorer" labels the DAgger steps (the house configs' teacher); PPO's
// rollouts do not call the teacher, whose labels train DAgger alone.
TEST(Lstde, TheFrontierTeacherLabelsDaggerAndPpoSkipsIt) {
  auto train = [](long long dagger_steps) {
    LstdeTrainOptions o;
    o.config.model = tiny_model();
    o.config.prior_scenes = "train:2";
    o.config.prior_frames = 4;
    auto& t = o.config.train;
    t.scenes = "train:2";
    t.envs = 2;
    t.rollout_steps = 16;
    t.threads = 1;
    t.teacher = "frontier_explorer";
    t.dagger_steps = dagger_steps;
    t.dagger_beta_steps = std::max(1LL, dagger_steps);
    t.bc_lr_decay_start = 0;
    t.ppo_steps = 64;
    o.max_updates = 2;
    return train_lstde(o);
  };
  const auto dagger = train(64);
  EXPECT_EQ(dagger.last.phase, "dagger");
  EXPECT_GE(dagger.last.accuracy, 0.0);
  EXPECT_LE(dagger.last.accuracy, 1.0);
  const auto ppo = train(0);
  EXPECT_EQ(ppo.last.phase, "ppo");
  EXPECT_LT(ppo.last.phases.teacher, 0.1 * dagger.last.phases.teacher)
      << "dagger " << dagger.last.phases.teacher << " s, ppo " << ppo.last.phases.teacher << " s";
  EXPECT_EQ(make_teacher_agent(LstdeConfig::from_json({{"train", {{"teacher", "frontier_explorer"}}}}), 1)->name(),
            "frontier-explorer");
}

}  // namespace
}  // namespace segnav::models::lstde
