// The supervised loop: which steps validate, report and checkpoint, from a resumed step to the
// end, and how a stop request or a step budget ends it.
#include "models/core/supervised_loop.h"

#include <gtest/gtest.h>

#include <vector>

namespace segnav::models::core {
namespace {

struct Calls {
  std::vector<long long> steps, validations, reports, checkpoints;
  std::vector<SupervisedTiming> timings;
};

SupervisedSteps recording(Calls& calls) {
  SupervisedSteps s;
  s.step = [&calls](long long step) { calls.steps.push_back(step); };
  s.validate = [&calls](long long step) { calls.validations.push_back(step); };
  s.report = [&calls](long long step, const SupervisedTiming& t) {
    calls.reports.push_back(step);
    calls.timings.push_back(t);
  };
  s.checkpoint = [&calls](long long step, double) { calls.checkpoints.push_back(step); };
  return s;
}

SupervisedSchedule schedule() {
  SupervisedSchedule s;
  s.total_steps = 10;
  s.first_step = 2;  // resumed
  s.log_every = 3;
  s.eval_every = 4;
  s.checkpoint_every = 5;
  s.items_per_step = 8;
  return s;
}

using Steps = std::vector<long long>;

TEST(SupervisedLoop, FromAResumedStepToTheEndOnTheSchedule) {
  Calls calls;
  const auto out = run_supervised_loop(schedule(), recording(calls));
  EXPECT_EQ(calls.steps, (Steps{2, 3, 4, 5, 6, 7, 8, 9})) << "each step is told how many came before it";
  EXPECT_EQ(calls.validations, (Steps{4, 8}));
  EXPECT_EQ(calls.reports, (Steps{3, 6, 9, 10})) << "every log_every steps and the end";
  EXPECT_EQ(calls.checkpoints, (Steps{5, 10, 10})) << "every checkpoint_every steps and once more at the end";
  EXPECT_EQ(out.step, 10);
  EXPECT_FALSE(out.stopped);
  ASSERT_EQ(calls.timings.size(), 4u);
  for (std::size_t k = 0; k < calls.timings.size(); ++k) {
    const auto& t = calls.timings[k];
    EXPECT_GT(t.items_per_s, 0);
    EXPECT_NEAR(t.eta_s, static_cast<double>((10 - calls.reports[k]) * 8) / t.items_per_s, 1e-9 + 1e-9 * t.eta_s);
  }
  EXPECT_EQ(calls.timings.back().eta_s, 0) << "nothing left at the end";
}

TEST(SupervisedLoop, ValidationRowsAndNoFinalRowWhenTheTrainerReportsTheEnd) {
  auto s = schedule();
  s.report_validations = true;
  s.skip_final_row = true;
  s.eval_every = 5;  // step 10 is the end: its validation is the trainer's final measurement
  Calls calls;
  run_supervised_loop(s, recording(calls));
  EXPECT_EQ(calls.validations, (Steps{5}));
  EXPECT_EQ(calls.reports, (Steps{3, 5, 6, 9}));
}

TEST(SupervisedLoop, AStopRequestOrAStepBudgetEndsItWithACheckpoint) {
  Calls calls;
  auto steps = recording(calls);
  int asked = 0;
  steps.should_stop = [&asked] { return ++asked > 3; };
  auto out = run_supervised_loop(schedule(), steps);
  EXPECT_TRUE(out.stopped);
  EXPECT_EQ(out.step, 5);
  EXPECT_EQ(calls.steps, (Steps{2, 3, 4}));
  EXPECT_EQ(calls.checkpoints, (Steps{5, 5})) << "its periodic one, then the one at the end";

  Calls budget;
  auto s = schedule();
  s.max_steps = 2;
  out = run_supervised_loop(s, recording(budget));
  EXPECT_FALSE(out.stopped);
  EXPECT_EQ(budget.steps, (Steps{2, 3}));
  EXPECT_EQ(budget.reports, (Steps{3}));
  EXPECT_EQ(budget.checkpoints, (Steps{4}));

  Calls done;
  s = schedule();
  s.first_step = 10;
  out = run_supervised_loop(s, recording(done));
  EXPECT_TRUE(done.steps.empty()) << "a run resumed at its end trains no more";
  EXPECT_EQ(done.checkpoints, (Steps{10}));
}

}  // namespace
}  // namespace segnav::models::core
