// The libtorch process settings every segnav entry point applies before touching a tensor:
// intra-op thread count (Debian's libtorch starts with one) and the compute device, which stays a
// parameter everywhere so that a CUDA-enabled libtorch runs the same code on a GPU.
#pragma once

#include <string>

namespace c10 {
struct Device;
}

namespace segnav::models {

struct TorchRuntimeInfo {
  int intra_op_threads;
  bool cuda_available;
  std::string version;
};

// threads <= 0 means one per hardware thread. Returns what is now in effect.
TorchRuntimeInfo configure_torch(int threads);

// The OpenMP team size of torch's kernels run from the calling thread only (at::set_num_threads
// would change it for every thread: its count is global). For a second thread of torch work,
// such as the trainer's actor beside its learner.
void set_calling_thread_torch_threads(int threads);

// Threads of the process's BLAS when it is OpenBLAS (Debian's libtorch links it), which keeps its
// own pool beside torch's: its idle threads spin on sched_yield for a while after every call.
// Returns the count before, or 0 (and does nothing) under another BLAS.
int set_blas_threads(int threads);

// "cpu", "cuda", "cuda:1": throws segnav::Error for anything else, or for CUDA when this libtorch
// has no CUDA device.
c10::Device parse_device(const std::string& name);

}  // namespace segnav::models
