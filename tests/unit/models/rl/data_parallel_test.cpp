// Two data-parallel ranks as two threads, each with its own TCPStore client and ProcessGroupGloo
// on 127.0.0.1: the all-reduce keeps their parameters identical, and a rank that leaves makes the
// other fail with a clear error instead of hanging.
#include "models/rl/data_parallel.h"

#include <gtest/gtest.h>

#include <thread>

#include "sims/core/check.h"
#include "test_policy.h"

namespace segnav::models::rl {
namespace {

TEST(DataParallel, TwoRanksHoldIdenticalParametersAfterSeveralUpdates) {
  const int port = free_loopback_port();
  std::vector<std::vector<torch::Tensor>> final_params(2);
  std::vector<std::vector<torch::Tensor>> first_params(2);
  std::vector<std::string> errors(2);
  auto rank_main = [&](int rank) {
    try {
      torch::manual_seed(100 + rank);  // different initial parameters: the broadcast must align them
      policy::GoalReacherNet net(testing::tiny_model());
      first_params[static_cast<std::size_t>(rank)] = testing::snapshot(*net);
      DataParallel dp({2, rank, "127.0.0.1", port, 20});
      dp.broadcast_parameters(net->parameters());
      torch::optim::Adam adam(net->parameters(), torch::optim::AdamOptions(1e-2));
      auto g = at::detail::createCPUGenerator(7 + rank);
      policy::PpoConfig config;
      for (int u = 0; u < 4; ++u) {
        // Each rank learns from its own data; only the averaged gradients keep them in step.
        auto rollout = testing::random_rollout(*net, 4, 4, 1000 * rank + u);
        bc_update(*net, adam, rollout, 1, 2, 0.5f, config, g,
                  [&](const std::vector<torch::Tensor>& p) { dp.average_gradients(p); });
      }
      const auto sums = dp.sum({1.0, static_cast<double>(rank)});
      EXPECT_DOUBLE_EQ(sums[0], 2.0);
      EXPECT_DOUBLE_EQ(sums[1], 1.0);
      EXPECT_GT(dp.seconds(), 0.0);
      final_params[static_cast<std::size_t>(rank)] = testing::snapshot(*net);
    } catch (const std::exception& e) {
      errors[static_cast<std::size_t>(rank)] = e.what();
    }
  };
  std::thread r1(rank_main, 1);
  rank_main(0);
  r1.join();
  ASSERT_EQ(errors[0], "");
  ASSERT_EQ(errors[1], "");
  ASSERT_FALSE(torch::equal(first_params[0][0], first_params[1][0]));
  ASSERT_EQ(final_params[0].size(), final_params[1].size());
  for (std::size_t i = 0; i < final_params[0].size(); ++i)
    EXPECT_TRUE(torch::equal(final_params[0][i], final_params[1][i])) << "parameter " << i;
  // The updates ran: some parameter moved (not necessarily the first, which may get no gradient
  // from this tiny batch).
  bool moved = false;
  for (std::size_t i = 0; i < final_params[0].size(); ++i) moved |= !torch::equal(final_params[0][i], first_params[0][i]);
  EXPECT_TRUE(moved);
}

TEST(DataParallel, ARankThatDiesMakesTheOtherFailWithAClearError) {
  const int port = free_loopback_port();
  std::string error;
  std::thread r1([&] {
    // Rank 1 joins, takes part in one all-reduce, then dies (its process group goes away).
    DataParallel dp({2, 1, "127.0.0.1", port, 3});
    auto p = torch::ones({8}, torch::requires_grad());
    p.mutable_grad() = torch::ones({8});
    dp.average_gradients({p});
  });
  try {
    DataParallel dp({2, 0, "127.0.0.1", port, 3});
    auto p = torch::ones({8}, torch::requires_grad());
    p.mutable_grad() = torch::full({8}, 3.f);
    dp.average_gradients({p});
    EXPECT_TRUE(torch::allclose(p.grad(), torch::full({8}, 2.f)));
    r1.join();
    dp.average_gradients({p});  // nobody on the other side any more
  } catch (const Error& e) {
    error = e.what();
  }
  if (r1.joinable()) r1.join();
  EXPECT_NE(error.find("rank 0/2"), std::string::npos) << error;
  EXPECT_NE(error.find("all-reduce failed"), std::string::npos) << error;
}

TEST(DataParallel, ARankThatNeverComesFailsTheRendezvous) {
  const int port = free_loopback_port();
  try {
    DataParallel dp({2, 0, "127.0.0.1", port, 1});
    FAIL() << "rendezvous with a missing rank succeeded";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("rendezvous failed"), std::string::npos) << e.what();
  }
}

TEST(DataParallel, RejectsABadRank) {
  EXPECT_THROW(DataParallel({2, 2, "127.0.0.1", 1234, 1}), Error);
}

}  // namespace
}  // namespace segnav::models::rl
