#include "haar/core/runtime.h"

#include <torch/torch.h>

#include <cstdlib>
#include <cstring>
#include <thread>

#ifdef __GLIBC__
#include <malloc.h>
#endif
#if defined(__linux__)
#include <dlfcn.h>
#endif

#include "haar/core/error.h"

namespace haar {

bool cuda_available() { return torch::cuda::is_available(); }

DeviceKind select_device(const std::string& spec) {
  if (spec == "cpu") return DeviceKind::Cpu;
  if (spec == "auto") return cuda_available() ? DeviceKind::Cuda : DeviceKind::Cpu;
  if (spec == "cuda" || spec.rfind("cuda:", 0) == 0) {
    if (!cuda_available()) throw ConfigError("--device " + spec + ": CUDA is not available in this build/machine (use --device cpu or auto)");
    return DeviceKind::Cuda;
  }
  throw ConfigError("--device: unknown device '" + spec + "' (use auto, cpu or cuda)");
}

std::string device_name(DeviceKind kind) { return kind == DeviceKind::Cuda ? "cuda" : "cpu"; }

int hardware_threads() {
  const unsigned n = std::thread::hardware_concurrency();
  return n == 0 ? 1 : static_cast<int>(n);
}

int set_threads(int n) {
  const int threads = n <= 0 ? hardware_threads() : n;
  torch::set_num_threads(threads);
  return threads;
}

std::launch worker_launch_policy() { return at::get_num_threads() > 1 ? std::launch::async : std::launch::deferred; }

void keep_freed_memory() {
#ifdef __GLIBC__
  const char* tunables = std::getenv("GLIBC_TUNABLES");
  if (tunables && std::strstr(tunables, "glibc.malloc.")) return;
  mallopt(M_MMAP_MAX, 0);
  mallopt(M_TRIM_THRESHOLD, -1);  // -1 disables trimming (mallopt(3))
#endif
}

std::string use_fastest_blas_kernels() {
#if defined(__linux__) && (defined(__x86_64__) || defined(__i386__))
  // Looked up at run time: the BLAS behind LibTorch may be another library, or none.
  using CoreName = char* (*)();
  using Hook = void (*)();
  const auto core_name = reinterpret_cast<CoreName>(dlsym(RTLD_DEFAULT, "openblas_get_corename"));
  if (!core_name) return "";
  const auto quit = reinterpret_cast<Hook>(dlsym(RTLD_DEFAULT, "gotoblas_dynamic_quit"));
  const auto init = reinterpret_cast<Hook>(dlsym(RTLD_DEFAULT, "gotoblas_dynamic_init"));
  const std::string chosen = core_name();
  const bool avx512 = __builtin_cpu_supports("avx512f") && __builtin_cpu_supports("avx512dq") && __builtin_cpu_supports("avx512bw") &&
                      __builtin_cpu_supports("avx512vl");
  if (chosen != "Haswell" || !avx512 || !quit || !init || std::getenv("OPENBLAS_CORETYPE")) return chosen;
  // gotoblas_dynamic_init picks the table named by OPENBLAS_CORETYPE, falling back itself where the OS
  // does not enable AVX-512 state.
  setenv("OPENBLAS_CORETYPE", "SkylakeX", 0);
  quit();
  init();
  return core_name();
#else
  return "";
#endif
}

void seed_everything(std::uint64_t seed) {
  torch::manual_seed(seed);
  if (torch::cuda::is_available()) torch::cuda::manual_seed_all(seed);
}

std::string torch_version() { return TORCH_VERSION; }

}  // namespace haar
