// Learning-rate schedules shared by the supervised trainers.
#pragma once

#include <algorithm>

namespace segnav::models::core {

// Linear warmup to `lr` over `warmup` steps, then linear decay to lr * end_fraction at `steps`.
inline double warmup_linear_decay(double lr, long long warmup, long long steps, double end_fraction, long long step) {
  if (step < warmup) return lr * static_cast<double>(step + 1) / static_cast<double>(warmup);
  const double span = static_cast<double>(std::max(1LL, steps - warmup));
  const double f = std::min(1.0, static_cast<double>(step - warmup) / span);
  return lr * (1 - f * (1 - end_fraction));
}

}  // namespace segnav::models::core
