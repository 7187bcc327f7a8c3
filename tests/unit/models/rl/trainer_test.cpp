// GoalReacher's training loop: it writes a checkpoint and resumes from it, an overlapped run acts
// with parameters one update old and is deterministic, and a stop request ends it with a checkpoint.
#include "models/rl/trainer.h"

#include <gtest/gtest.h>

#include <filesystem>
#include <string>
#include <vector>

#include "models/core/checkpoint.h"
#include "models/policy/goalreacher.h"
#include "sims/core/check.h"
#include "tests/support/temp_dir_test.h"
#include "test_policy.h"

namespace segnav::models::rl {
namespace {

namespace fs = std::filesystem;

struct TrainerTest : segnav::test::TempDirTest {};

// A tiny network on 2 environments × 8 steps (16 steps per update), DAgger for dagger_steps.
policy::GoalReacherConfig tiny_training(long long dagger_steps, long long ppo_steps) {
  policy::GoalReacherConfig c;
  c.model = testing::tiny_model();
  c.task.rgb = false;
  c.train.envs = 2;
  c.train.rollout_steps = 8;
  c.train.scenes = "train:4";
  c.train.threads = 1;
  c.train.dagger_steps = dagger_steps;
  c.train.ppo_steps = ppo_steps;
  c.train.ppo.minibatches = 1;
  c.train.bc_minibatches = 1;
  return c;
}

TEST_F(TrainerTest, TrainingWritesACheckpointAndResumesFromIt) {
  auto c = tiny_training(32, 16);  // two DAgger updates, then PPO
  c.train.checkpoint_every = 1;
  TrainOptions o;
  o.config = c;
  o.out_dir = dir.string();
  o.max_updates = 3;
  std::vector<std::string> phases;
  TrainHooks hooks;
  hooks.on_update = [&](const TrainProgress& p) { phases.push_back(p.phase); };
  auto first = train_goalreacher(o, hooks);
  EXPECT_EQ(first.step, 48);
  EXPECT_EQ(first.updates, 3);
  EXPECT_EQ(phases, (std::vector<std::string>{"dagger", "dagger", "ppo"}));
  const auto meta = read_checkpoint_meta(first.checkpoint, "goalreacher");
  EXPECT_EQ(meta.step, 48);

  o.resume = first.checkpoint;
  o.config.train.ppo_steps = 32;  // continue to 64 steps: one more update
  o.max_updates = -1;
  auto second = train_goalreacher(o, hooks);
  EXPECT_EQ(second.step, 64);
  EXPECT_EQ(second.updates, 4);
  EXPECT_NE(load_goalreacher_agent(second.checkpoint, "cpu"), nullptr);

  o.config.model.hidden_size = 24;  // another model: refused
  EXPECT_THROW(train_goalreacher(o, hooks), Error);
}

// Trains `updates` updates of the tiny config (two DAgger updates, then PPO) into `out` and
// returns the final network's parameters flattened.
torch::Tensor trained_parameters(bool overlap, int updates, const std::string& out, std::vector<std::string>* phases = nullptr) {
  auto c = tiny_training(32, 32);
  c.train.overlap = overlap;
  TrainOptions o;
  o.config = c;
  o.out_dir = out;
  o.max_updates = updates;
  TrainHooks hooks;
  if (phases) hooks.on_update = [&](const TrainProgress& p) { phases->push_back(p.phase); };
  const auto result = train_goalreacher(o, hooks);
  EXPECT_EQ(result.updates, updates);
  EXPECT_EQ(result.step, 16 * updates);
  policy::GoalReacherNet net(c.model);
  load_checkpoint(result.checkpoint, "goalreacher", *net, nullptr);
  std::vector<torch::Tensor> flat;
  for (const auto& p : net->parameters()) flat.push_back(p.detach().flatten());
  return torch::cat(flat);
}

TEST_F(TrainerTest, OverlappedTrainingActsWithParametersOneUpdateOldAndIsDeterministic) {
  // Rollout 0 is collected with the initial parameters either way, so one update gives the same
  // network; rollout 1 is collected with the initial parameters when overlapped and with those
  // after update 1 when serial, so from then on the two differ.
  const auto serial_1 = trained_parameters(false, 1, path("s1"));
  const auto overlap_1 = trained_parameters(true, 1, path("o1"));
  EXPECT_TRUE(torch::equal(serial_1, overlap_1));
  std::vector<std::string> phases;
  const auto overlap_a = trained_parameters(true, 4, path("oa"), &phases);
  EXPECT_EQ(phases, (std::vector<std::string>{"dagger", "dagger", "ppo", "ppo"}));
  const auto overlap_b = trained_parameters(true, 4, path("ob"));
  EXPECT_TRUE(torch::equal(overlap_a, overlap_b)) << "the actor thread made the run depend on timing";
  const auto serial_4 = trained_parameters(false, 4, path("s4"));
  EXPECT_FALSE(torch::equal(serial_4, overlap_a));
}

TEST_F(TrainerTest, AStopRequestEndsAnOverlappedRunWithACheckpoint) {
  TrainOptions o;
  o.config = tiny_training(1'000'000, 0);
  o.out_dir = dir.string();
  int steps = 0;
  TrainHooks hooks;
  hooks.on_step = [&](sim::env::VectorEnv&) { return ++steps < 20; };  // stops during rollout 2
  const auto result = train_goalreacher(o, hooks);
  EXPECT_EQ(steps, 20);
  EXPECT_LE(result.updates, 2);
  EXPECT_TRUE(fs::exists(result.checkpoint));
}

}  // namespace
}  // namespace segnav::models::rl
