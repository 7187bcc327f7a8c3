// Statistics over a few independent runs (seeds): the mean with a 95 % interval from Student's t,
// and the paired difference of two conditions run with the same seeds. Episode metrics use the
// cluster bootstrap over scenes instead (sims/task/intervals.h); a handful of training runs is
// too few to resample. Torch-free.
#pragma once

#include <nlohmann/json.hpp>
#include <vector>

namespace segnav::models {

struct SeedInterval {
  int runs = 0;
  double mean = 0, std = 0;  // std: the sample standard deviation (n − 1), 0 for one run
  double low = 0, high = 0;  // mean ± t(0.975, n − 1) · std / √n; the mean itself for one run
  nlohmann::json to_json() const;
};

// Student's t quantile at 0.975 for `degrees` of freedom (1 or more; past 30 the normal's 1.96
// is within 4 %, and the table steps down to it).
double student_t_975(int degrees);

SeedInterval seed_interval(const std::vector<double>& values);

// b[k] − a[k] over the seeds both have (the first min(|a|, |b|)), as a SeedInterval: the paired
// difference of two conditions that share each seed's data order and head initialisation.
SeedInterval paired_seed_difference(const std::vector<double>& a, const std::vector<double>& b);

}  // namespace segnav::models
