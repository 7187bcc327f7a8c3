#include "sims/core/thread_pool.h"

#include <gtest/gtest.h>

#include <atomic>
#include <stdexcept>

namespace segnav {
namespace {

TEST(ThreadPool, RunsEveryItemOnce) {
  for (int threads : {1, 2, 4}) {
    ThreadPool pool(threads);
    for (int round = 0; round < 50; ++round) {
      std::vector<std::atomic<int>> hits(97);
      pool.parallel_for(97, [&](int i, int thread) {
        ASSERT_LT(thread, pool.size());
        ++hits[static_cast<std::size_t>(i)];
      });
      for (auto& h : hits) ASSERT_EQ(h.load(), 1);
    }
  }
}

TEST(ThreadPool, RethrowsTheFirstErrorAfterFinishingTheRest) {
  ThreadPool pool(2);
  std::atomic<int> done{0};
  EXPECT_THROW(pool.parallel_for(20,
                                 [&](int i, int) {
                                   ++done;
                                   if (i == 7) throw std::runtime_error("item 7");
                                 }),
               std::runtime_error);
  EXPECT_EQ(done.load(), 20);
  pool.parallel_for(3, [&](int, int) { ++done; });  // still usable
  EXPECT_EQ(done.load(), 23);
}

}  // namespace
}  // namespace segnav
