#include "models/core/seed_statistics.h"

#include <algorithm>
#include <cmath>

#include "sims/core/check.h"

namespace segnav::models {

double student_t_975(int degrees) {
  SEGNAV_CHECK(degrees >= 1, "student_t_975: at least one degree of freedom");
  // Two-sided 95 % quantiles of Student's t for 1 ... 30 degrees of freedom.
  static constexpr double kTable[] = {12.706, 4.303, 3.182, 2.776, 2.571, 2.447, 2.365, 2.306, 2.262, 2.228,
                                      2.201,  2.179, 2.160, 2.145, 2.131, 2.120, 2.110, 2.101, 2.093, 2.086,
                                      2.080,  2.074, 2.069, 2.064, 2.060, 2.056, 2.052, 2.048, 2.045, 2.042};
  if (degrees <= 30) return kTable[degrees - 1];
  if (degrees <= 60) return 2.000;
  if (degrees <= 120) return 1.980;
  return 1.960;
}

SeedInterval seed_interval(const std::vector<double>& values) {
  SeedInterval s;
  s.runs = static_cast<int>(values.size());
  if (values.empty()) return s;
  for (double v : values) s.mean += v;
  s.mean /= static_cast<double>(values.size());
  s.low = s.high = s.mean;
  if (values.size() < 2) return s;
  double squares = 0;
  for (double v : values) squares += (v - s.mean) * (v - s.mean);
  s.std = std::sqrt(squares / static_cast<double>(values.size() - 1));
  const double half = student_t_975(s.runs - 1) * s.std / std::sqrt(static_cast<double>(s.runs));
  s.low = s.mean - half;
  s.high = s.mean + half;
  return s;
}

SeedInterval paired_seed_difference(const std::vector<double>& a, const std::vector<double>& b) {
  std::vector<double> d(std::min(a.size(), b.size()));
  for (std::size_t k = 0; k < d.size(); ++k) d[k] = b[k] - a[k];
  return seed_interval(d);
}

nlohmann::json SeedInterval::to_json() const {
  return {{"runs", runs}, {"mean", mean}, {"std", std}, {"low", low}, {"high", high}};
}

}  // namespace segnav::models
