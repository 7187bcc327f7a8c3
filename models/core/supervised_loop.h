// The loop every supervised trainer runs (the segmenter, SegDT's offline phase, the downstream
// tasks): optimiser steps from where a resumed checkpoint left off to the run's end, a stop
// request checked before each step, periodic validation, progress rows with elapsed time,
// throughput and ETA, periodic checkpoints and one at the end. The trainer supplies what a step,
// a validation, a report and a checkpoint are; the loop decides when each happens. Torch-free.
#pragma once

#include <functional>

namespace segnav::models::core {

struct SupervisedSchedule {
  long long total_steps = 0;  // the run ends at this step
  long long first_step = 0;   // the step it starts from (a resumed checkpoint's)
  long long max_steps = -1;   // at most this many steps in this call (-1: to the end)
  int log_every = 1;          // a progress row every this many steps, and at the end
  int eval_every = 0;         // validation every this many steps (0: none)
  int checkpoint_every = 0;   // a checkpoint every this many steps (0: at the end only)
  long long items_per_step = 1;  // what throughput counts per step: frames, windows, samples
  // A validation's step also gets a row (its numbers in it), besides the log_every ones.
  bool report_validations = false;
  // No row for the end step: the trainer reports the end with its final measurement.
  bool skip_final_row = false;
};

struct SupervisedTiming {
  double elapsed_s = 0;    // since this call started
  double items_per_s = 0;  // items_per_step x steps done in this call / elapsed
  double eta_s = 0;        // to total_steps at that rate
};

struct SupervisedSteps {
  std::function<void(long long step)> step;  // one optimiser step; `step` counts those before it
  std::function<bool()> should_stop = {};    // checked before each step
  std::function<void(long long step)> validate = {};                           // after step `step`
  std::function<void(long long step, const SupervisedTiming& timing)> report = {};  // a progress row
  // Every checkpoint_every steps and once at the end; `elapsed_s` since this call started.
  std::function<void(long long step, double elapsed_s)> checkpoint = {};
};

struct SupervisedOutcome {
  long long step = 0;    // the last step done
  double seconds = 0;    // this call's wall time
  bool stopped = false;  // ended by should_stop
};

SupervisedOutcome run_supervised_loop(const SupervisedSchedule& schedule, const SupervisedSteps& steps);

}  // namespace segnav::models::core
