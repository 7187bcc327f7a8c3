// Private to sims/dataset: the generators' loop over scenes. Scenes are made side by side on a
// thread pool in waves of a few scenes per thread (enough to even out slow scenes, few enough that
// a wave's samples stay small next to a whole dataset), and each wave's samples are handed on in
// scene order, so the output is the same at any thread count.
#pragma once

#include <algorithm>
#include <functional>
#include <mutex>
#include <vector>

#include "sims/core/thread_pool.h"

namespace segnav::sim::dataset::detail {

inline constexpr int kScenesPerThreadPerWave = 4;

// make(plan) -> std::vector<Sample> for one scene (run on the pool); take(Sample&&) in scene order
// on the calling thread; progress(samples done, total) after every scene.
template <class Plan, class Make, class Take>
void generate_in_waves(const std::vector<Plan>& plans, int threads, int total, Make make, Take take,
                       const std::function<void(int, int)>& progress) {
  using Samples = decltype(make(plans.front()));
  ThreadPool pool(threads);
  const std::size_t wave = static_cast<std::size_t>(kScenesPerThreadPerWave * pool.size());
  int done = 0;
  std::mutex progress_mutex;
  for (std::size_t first = 0; first < plans.size(); first += wave) {
    const std::size_t n = std::min(wave, plans.size() - first);
    std::vector<Samples> samples(n);
    pool.parallel_for(static_cast<int>(n), [&](int i, int) {
      const auto k = static_cast<std::size_t>(i);
      samples[k] = make(plans[first + k]);
      std::lock_guard<std::mutex> lock(progress_mutex);
      done += static_cast<int>(samples[k].size());
      if (progress) progress(done, total);
    });
    for (auto& scene : samples)
      for (auto& s : scene) take(std::move(s));
  }
}

}  // namespace segnav::sim::dataset::detail
