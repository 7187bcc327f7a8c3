// SAC's replay buffer for frame-stacked observations. Each step of each environment stream is
// stored once: its RGB frame (uint8), its sensor vector, the action taken, the reward and whether
// it ended the episode. An observation is the stack of the last F steps of its stream (the
// episode's first frame repeated before its start), so a transition is a window of F + 1 stored
// steps and no frame is kept F times. A ring of fixed capacity, the oldest step dropped first;
// the capacity is the smaller of the configured count and what the memory cap holds, and a cap
// that cannot hold one batch is an error saying so.
//
// A step can be sampled once the next step of its stream has arrived, or when it ended its
// episode (its target does not bootstrap: success is terminal, and a time-out is treated as
// terminal too, since the last observation of an episode is never rendered). Thread-safe: workers'
// receiver threads add while the learner samples.
#pragma once

#include <cstdint>
#include <map>
#include <mutex>
#include <random>
#include <string>
#include <vector>

#include "models/sac/sac_update.h"

namespace segnav::models::sac {

struct ReplayStep {
  const std::uint8_t* frame = nullptr;  // H x W x 3
  const float* sensors = nullptr;       // S
  float action[2] = {0, 0};
  float reward = 0;
  bool episode_start = false;
  bool episode_end = false;
};

class ReplayBuffer {
 public:
  // Throws segnav::Error when memory_mb cannot hold batch_size transitions' windows.
  ReplayBuffer(int capacity, int memory_mb, int batch_size, int frame_stack, int height, int width, int sensor_size,
               std::uint64_t seed);

  // Appends the next step of `stream` (a worker's environment).
  void add(std::int64_t stream, const ReplayStep& step);
  // A batch of transitions drawn uniformly from the complete ones.
  SacBatch sample(int batch_size);

  // The whole buffer as it is, for a job that resumes after a preemption: the held steps, their
  // links and the sampler's state. load() needs the same geometry (capacity, frames, sensors) and
  // closes every stream, since the workers that fed them are gone (their clients' ids are reused).
  // Both throw segnav::Error naming the file.
  void save(const std::string& path) const;
  void load(const std::string& path);

  int capacity() const { return capacity_; }
  std::int64_t size() const;        // steps held
  std::int64_t samplable() const;   // steps that can be sampled now
  std::int64_t added() const;       // steps ever added
  static std::size_t step_bytes(int height, int width, int sensor_size);

 private:
  std::int64_t slot(std::int64_t id) const { return id % capacity_; }
  bool holds(std::int64_t id) const { return id >= 0 && id < next_id_ && id >= next_id_ - capacity_; }
  bool complete(std::int64_t id) const;
  // f(array, elements) for each per-step array over the first `steps` slots, in file order.
  template <class F>
  void for_each_array(std::size_t steps, F&& f) {
    f(frames_, steps * frame_bytes_);
    f(sensors_, steps * static_cast<std::size_t>(sensor_size_));
    f(actions_, steps * 2);
    f(rewards_, steps);
    f(ends_, steps);
    f(prev_, steps);
    f(next_, steps);
  }
  template <class F>
  void for_each_array(std::size_t steps, F&& f) const {
    const_cast<ReplayBuffer*>(this)->for_each_array(steps, [&](const auto& v, std::size_t n) { f(v, n); });
  }

  int capacity_, frame_stack_, height_, width_, sensor_size_;
  std::size_t frame_bytes_;
  std::vector<std::uint8_t> frames_;
  std::vector<float> sensors_, actions_, rewards_;
  std::vector<std::uint8_t> ends_;
  std::vector<std::int64_t> prev_, next_;  // ids within the stream, -1: none
  std::map<std::int64_t, std::int64_t> last_of_stream_;
  std::int64_t next_id_ = 0;
  mutable std::mutex mutex_;
  std::mt19937_64 rng_;
};

}  // namespace segnav::models::sac
