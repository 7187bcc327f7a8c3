#include "models/core/supervised_loop.h"

#include <algorithm>
#include <chrono>

namespace segnav::models::core {

SupervisedOutcome run_supervised_loop(const SupervisedSchedule& s, const SupervisedSteps& steps) {
  using Clock = std::chrono::steady_clock;
  const auto start = Clock::now();
  const auto elapsed = [&] { return std::chrono::duration<double>(Clock::now() - start).count(); };
  const auto every = [](long long step, long long n) { return n > 0 && step % n == 0; };
  SupervisedOutcome out;
  long long step = s.first_step;
  while (step < s.total_steps && (s.max_steps < 0 || step - s.first_step < s.max_steps)) {
    if (steps.should_stop && steps.should_stop()) {
      out.stopped = true;
      break;
    }
    steps.step(step);
    ++step;
    const bool end = step == s.total_steps;
    bool validated = false;
    if (steps.validate && every(step, s.eval_every) && !(end && s.skip_final_row)) {
      steps.validate(step);
      validated = true;
    }
    const bool row = every(step, s.log_every) || end || (validated && s.report_validations);
    if (steps.report && row && !(end && s.skip_final_row)) {
      SupervisedTiming t;
      t.elapsed_s = elapsed();
      t.items_per_s = static_cast<double>((step - s.first_step) * s.items_per_step) / std::max(1e-9, t.elapsed_s);
      t.eta_s = t.items_per_s > 0 ? static_cast<double>((s.total_steps - step) * s.items_per_step) / t.items_per_s : 0;
      steps.report(step, t);
    }
    if (steps.checkpoint && every(step, s.checkpoint_every)) steps.checkpoint(step, elapsed());
  }
  if (steps.checkpoint) steps.checkpoint(step, elapsed());
  out.step = step;
  out.seconds = elapsed();
  return out;
}

}  // namespace segnav::models::core
