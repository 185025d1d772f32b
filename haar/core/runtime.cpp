#include "haar/core/runtime.h"

#include <ATen/CPUGeneratorImpl.h>
#include <torch/torch.h>

#include <dlfcn.h>
#include <sys/resource.h>
#include <unistd.h>

#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <thread>

#ifdef __GLIBC__
#include <malloc.h>
#endif

#include "haar/core/error.h"

namespace haar {

bool cuda_available() { return torch::cuda::is_available(); }

std::string select_device(const std::string& spec) {
  if (spec == "cpu") return "cpu";
  if (spec == "auto") return cuda_available() ? "cuda" : "cpu";
  if (spec == "cuda" || spec.rfind("cuda:", 0) == 0) {
    if (!cuda_available()) {
      // A CPU-only build never loads libtorch_cuda; a CUDA build on a machine without a GPU does.
      if (!dlopen("libtorch_cuda.so", RTLD_NOW | RTLD_NOLOAD))
        throw ConfigError("--device " + spec + ": this build's LibTorch " + std::string(TORCH_VERSION) +
                          " has no CUDA; use --device cpu, or build with scripts/build.sh --torch pip --cuda");
      throw ConfigError("--device " + spec + ": no CUDA device visible; use --device cpu");
    }
    if (spec == "cuda") return spec;
    const std::string index = spec.substr(5);
    const int visible = static_cast<int>(torch::cuda::device_count());
    const bool digits = !index.empty() && index.size() < 4 && index.find_first_not_of("0123456789") == std::string::npos;
    if (!digits || std::stoi(index) >= visible)
      throw ConfigError("--device " + spec + ": " + std::to_string(visible) + " CUDA device(s) visible; use cuda:0 … cuda:" +
                        std::to_string(visible - 1) + " (CUDA_VISIBLE_DEVICES renumbers them)");
    return spec;
  }
  throw ConfigError("--device: unknown device '" + spec + "' (use auto, cpu, cuda or cuda:N)");
}

int hardware_threads() {
  const unsigned n = std::thread::hardware_concurrency();
  return n == 0 ? 1 : static_cast<int>(n);
}

int set_threads(int n) {
  // Ranks sharing a machine (torchrun and haar_launch set LOCAL_WORLD_SIZE) share its cores.
  int sharing = 1;
  if (const char* local = std::getenv("LOCAL_WORLD_SIZE")) sharing = std::max(1, std::atoi(local));
  const int threads = n <= 0 ? std::max(1, hardware_threads() / sharing) : n;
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

void seed_everything(std::uint64_t seed) {
  torch::manual_seed(seed);
  if (torch::cuda::is_available()) torch::cuda::manual_seed_all(seed);
}

std::string torch_version() { return TORCH_VERSION; }

std::uint64_t memory_limit_bytes() {
  const long pages = sysconf(_SC_PHYS_PAGES), page = sysconf(_SC_PAGE_SIZE);
  std::uint64_t limit = pages > 0 && page > 0 ? static_cast<std::uint64_t>(pages) * static_cast<std::uint64_t>(page) : UINT64_MAX;
  rlimit as{};
  if (getrlimit(RLIMIT_AS, &as) == 0 && as.rlim_cur != RLIM_INFINITY) limit = std::min<std::uint64_t>(limit, as.rlim_cur);
  // This process's cgroup, from /proc/self/cgroup: v2 "0::/path" (memory.max, "max" when unlimited) or
  // v1 "N:memory:/path" (memory.limit_in_bytes, a huge number when unlimited).
  std::ifstream self("/proc/self/cgroup");
  for (std::string line; std::getline(self, line);) {
    std::string file;
    if (line.rfind("0::", 0) == 0) file = "/sys/fs/cgroup" + line.substr(3) + "/memory.max";
    else if (const auto at = line.find(":memory:"); at != std::string::npos)
      file = "/sys/fs/cgroup/memory" + line.substr(at + 8) + "/memory.limit_in_bytes";
    std::ifstream in(file);
    std::uint64_t cg = 0;
    if (!file.empty() && in >> cg && cg > 0) limit = std::min(limit, cg);
  }
  return limit;
}

std::string format_bytes(double bytes) {
  char buf[32];
  if (bytes >= 1e12) std::snprintf(buf, sizeof buf, "%.1f TB", bytes / 1e12);
  else if (bytes >= 1e9) std::snprintf(buf, sizeof buf, "%.1f GB", bytes / 1e9);
  else std::snprintf(buf, sizeof buf, "%.0f MB", bytes / 1e6);
  return buf;
}

bool cpu_bf16_accumulates_in_fp32() {
  static const bool fp32_sums = [] {
    torch::NoGradGuard no_grad;
    at::Generator g = at::make_generator<at::CPUGeneratorImpl>(1);
    const torch::Tensor a = torch::randn({16, 512}, g).to(torch::kBFloat16), b = torch::randn({512, 16}, g).to(torch::kBFloat16);
    const torch::Tensor exact = torch::mm(a.to(torch::kFloat), b.to(torch::kFloat));
    const torch::Tensor bf16 = torch::mm(a, b).to(torch::kFloat);
    // fp32 sums leave only the output's rounding (~0.3 %); bf16 sums over 512 terms several percent.
    return ((bf16 - exact).norm() / exact.norm()).item<double>() < 0.01;
  }();
  return fp32_sums;
}

}  // namespace haar
