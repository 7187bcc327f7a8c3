#include "models/core/torch_runtime.h"

#include <torch/torch.h>

#include <dlfcn.h>
#include <omp.h>

#include <thread>

#include "sims/core/check.h"

namespace segnav::models {

TorchRuntimeInfo configure_torch(int threads) {
  if (threads <= 0) threads = static_cast<int>(std::max(1u, std::thread::hardware_concurrency()));
  at::set_num_threads(threads);
  return {at::get_num_threads(), torch::cuda::is_available(), TORCH_VERSION};
}

void set_calling_thread_torch_threads(int threads) { omp_set_num_threads(std::max(1, threads)); }

int set_blas_threads(int threads) {
  // Looked up at run time: segnav does not link OpenBLAS itself.
  using Get = int (*)();
  using Set = void (*)(int);
  auto get = reinterpret_cast<Get>(dlsym(RTLD_DEFAULT, "openblas_get_num_threads"));
  auto set = reinterpret_cast<Set>(dlsym(RTLD_DEFAULT, "openblas_set_num_threads"));
  if (!get || !set) return 0;
  const int before = get();
  set(std::max(1, threads));
  return before;
}

c10::Device parse_device(const std::string& name) {
  c10::Device device(c10::kCPU);
  try {
    device = c10::Device(name);
  } catch (const c10::Error&) {
    throw Error("unknown device '" + name + "': use cpu, cuda or cuda:N");
  }
  SEGNAV_CHECK(device.is_cpu() || device.is_cuda(),
               "unsupported device '" + name + "': use cpu, cuda or cuda:N");
  if (device.is_cuda()) {
    SEGNAV_CHECK(torch::cuda::is_available(),
                 "device '" + name + "' requested but this libtorch sees no CUDA device; use cpu");
    SEGNAV_CHECK(device.index() < static_cast<int>(torch::cuda::device_count()),
                 "device '" + name + "' does not exist: " +
                     std::to_string(torch::cuda::device_count()) + " CUDA device(s)");
  }
  return device;
}

}  // namespace segnav::models
