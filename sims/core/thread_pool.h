// A fixed pool of worker threads for data-parallel loops (render tiles, vectorised environments).
// The calling thread works too, so a pool of size 1 runs everything inline with no hand-off.
#pragma once

#include <atomic>
#include <condition_variable>
#include <cstdint>
#include <exception>
#include <functional>
#include <mutex>
#include <thread>
#include <vector>

namespace segnav {

class ThreadPool {
 public:
  // `threads` is the total number of threads that run a loop, including the caller; 0 = hardware.
  explicit ThreadPool(int threads);
  ~ThreadPool();
  ThreadPool(const ThreadPool&) = delete;
  ThreadPool& operator=(const ThreadPool&) = delete;

  int size() const { return static_cast<int>(workers_.size()) + 1; }

  // Calls fn(item, thread_index) once for every item in [0, count), spread over the pool, and
  // returns when all are done. thread_index is in [0, size()). Not re-entrant. If fn throws, the
  // remaining items still run and the first exception is rethrown here.
  void parallel_for(int count, const std::function<void(int item, int thread)>& fn);

 private:
  void worker_loop(int thread_index);
  void run_items(int thread_index);

  std::vector<std::thread> workers_;
  std::mutex mutex_;
  std::condition_variable wake_;
  const std::function<void(int, int)>* job_ = nullptr;
  int job_count_ = 0;
  std::uint64_t generation_ = 0;
  std::atomic<int> next_item_{0};
  std::atomic<int> busy_workers_{0};
  std::atomic<std::uint64_t> published_generation_{0};
  bool stopping_ = false;
  std::mutex error_mutex_;
  std::exception_ptr error_;
};

}  // namespace segnav
