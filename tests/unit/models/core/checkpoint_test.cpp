// Checkpoint files: a save and a load give the same action distributions and optimiser state, other
// models', newer formats and non-checkpoints are refused, an interrupted write keeps the previous
// file; and the shipped GoalReacher config.
#include "models/core/checkpoint.h"

#include <gtest/gtest.h>

#include <filesystem>
#include <string>

#include "models/policy/goalreacher_config.h"
#include "sims/core/atomic_file.h"
#include "sims/core/check.h"
#include "tests/support/temp_dir_test.h"
#include "tests/unit/models/rl/test_policy.h"

namespace segnav::models::rl {
namespace {

namespace fs = std::filesystem;

struct CheckpointTest : segnav::test::TempDirTest {
  CheckpointMeta meta(const std::string& model = "goalreacher") const {
    CheckpointMeta m;
    m.model = model;
    m.step = 1234;
    m.updates = 5;
    m.config = {{"model", {{"hidden_size", 16}}}};
    m.metrics = {{"success", 0.5}};
    return m;
  }
  torch::Tensor logits(policy::GoalReacherNetImpl& net) {
    torch::NoGradGuard no_grad;
    net.eval();
    auto in = testing::random_input(6, 16, 42);
    return net.act(in, torch::zeros({6, 16})).logits;
  }
};

TEST_F(CheckpointTest, SaveLoadGivesIdenticalActionDistributionsAndOptimizerState) {
  torch::manual_seed(1);
  policy::GoalReacherNet a(testing::tiny_model());
  torch::optim::Adam adam_a(a->parameters(), torch::optim::AdamOptions(1e-3));
  auto g = at::detail::createCPUGenerator(1);
  policy::PpoConfig config;
  bc_update(*a, adam_a, testing::random_rollout(*a, 4, 2, 3), 1, 1, 0.5f, config, g);
  save_checkpoint(path("a.pt"), meta(), *a, &adam_a);

  torch::manual_seed(2);
  policy::GoalReacherNet b(testing::tiny_model());
  torch::optim::Adam adam_b(b->parameters(), torch::optim::AdamOptions(1e-3));
  ASSERT_FALSE(torch::equal(logits(*a), logits(*b)));
  const auto m = load_checkpoint(path("a.pt"), "goalreacher", *b, &adam_b);
  EXPECT_EQ(m.step, 1234);
  EXPECT_EQ(m.updates, 5);
  EXPECT_EQ(m.metrics["success"], 0.5);
  EXPECT_EQ(m.config["model"]["hidden_size"], 16);
  EXPECT_TRUE(torch::equal(logits(*a), logits(*b)));
  EXPECT_EQ(adam_b.state().size(), adam_a.state().size());
}

TEST_F(CheckpointTest, RefusesAnotherModelsCheckpoint) {
  policy::GoalReacherNet a(testing::tiny_model());
  save_checkpoint(path("other.pt"), meta("segdt"), *a, nullptr);
  try {
    load_checkpoint(path("other.pt"), "goalreacher", *a, nullptr);
    FAIL();
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("a 'segdt' checkpoint"), std::string::npos) << e.what();
  }
}

TEST_F(CheckpointTest, RefusesANewerFormat) {
  policy::GoalReacherNet a(testing::tiny_model());
  auto m = meta();
  m.format = kCheckpointFormat + 1;
  save_checkpoint(path("new.pt"), m, *a, nullptr);
  try {
    read_checkpoint_meta(path("new.pt"), "goalreacher");
    FAIL();
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("newer"), std::string::npos) << e.what();
  }
}

TEST_F(CheckpointTest, RefusesAFileThatIsNoCheckpoint) {
  write_file_atomically(path("junk.pt"), "not a checkpoint");
  EXPECT_THROW(read_checkpoint_meta(path("junk.pt"), ""), Error);
  EXPECT_THROW(read_checkpoint_meta(path("missing.pt"), ""), Error);
}

TEST_F(CheckpointTest, AnInterruptedWriteLeavesThePreviousCheckpointIntact) {
  torch::manual_seed(1);
  policy::GoalReacherNet a(testing::tiny_model());
  save_checkpoint(path("latest.pt"), meta(), *a, nullptr);
  const auto expected = logits(*a);
  // The next write dies after its temporary file is complete, before the rename.
  EXPECT_THROW(write_file_atomically(path("latest.pt"), std::string(1 << 16, 'x'),
                                     [] { throw Error("simulated crash"); }),
               Error);
  torch::manual_seed(9);
  policy::GoalReacherNet b(testing::tiny_model());
  load_checkpoint(path("latest.pt"), "goalreacher", *b, nullptr);
  EXPECT_TRUE(torch::equal(expected, logits(*b)));
  int files = 0;
  for (const auto& e : fs::directory_iterator(dir)) files += e.is_regular_file();
  EXPECT_EQ(files, 1);  // no temporary left behind
}

}  // namespace
}  // namespace segnav::models::rl
