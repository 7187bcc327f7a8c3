// The stop option GoalReacher and SegDT share (policy::pick_actions applies it).
#pragma once

#include "sims/core/fields.h"

namespace segnav::models::agents {

struct StopOptions {
  float stop_confidence = 0.f;
};

inline const FieldTable<StopOptions>& stop_options_table() {
  static const auto t = FieldTable<StopOptions>().add(
      "stop_confidence", &StopOptions::stop_confidence,
      "stop only when stop's probability is at least this; a stop below it becomes the most likely other action "
      "(0: the most likely action, stop included; 1: never stop by itself)",
      {0, 1});
  return t;
}

}  // namespace segnav::models::agents
