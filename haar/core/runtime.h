#pragma once
// Process-wide runtime settings: compute device, intra-op threads, global seed. The header is
// torch-free so geometry-only tools stay quick to compile; torch code builds a device with
// torch::Device(select_device(spec)).
#include <cstdint>
#include <future>
#include <string>

namespace haar {

// The LibTorch device string of a --device value: "auto" → "cuda" when a CUDA device is visible, else
// "cpu"; "cuda" and "cuda:N" are checked against the visible devices (ConfigError naming the fix: use
// --device cpu, or a CUDA build); torch code builds torch::Device(select_device(spec)).
std::string select_device(const std::string& spec);
bool cuda_available();

// n <= 0 means all hardware threads, shared by the LOCAL_WORLD_SIZE ranks of a data-parallel run on one
// machine. LibTorch defaults to half the cores (1 on a 2-core machine).
int set_threads(int n);
int hardware_threads();

// For single-threaded C++ work (rendering, push-out) run as std::async tasks: real threads when LibTorch
// has more than one intra-op thread, in turn on the caller's thread under --threads 1.
std::launch worker_launch_policy();

// glibc serves every allocation above its mmap threshold (at most 32 MiB) with a fresh mmap and unmaps it
// on free, so each large activation of a forward is page-faulted in again: in bench_unet that was about a
// third of a bf16 paper-U-Net forward, spent in the kernel. This serves large blocks from the heap and
// never trims it, so freed blocks stay mapped for the next forward, the way LibTorch's CUDA caching
// allocator keeps GPU memory. The process keeps its peak footprint until exit, so only the inference
// tools and `haar_data encode` call it (training's thread pools would each keep their peak). No-op off glibc, or when the user
// sets malloc tunables of their own (GLIBC_TUNABLES=glibc.malloc…).
void keep_freed_memory();

// Seeds LibTorch's CPU and CUDA generators. Library code should still derive explicit generators
// (haar/core/rng.h) so results do not depend on call order.
void seed_everything(std::uint64_t seed);

std::string torch_version();

// Bytes this process may hold: the smallest of physical memory, the address-space limit (ulimit -v) and
// the cgroup's memory.max. What a model's size is checked against before it is allocated.
std::uint64_t memory_limit_bytes();
// "12.3 GB"
std::string format_bytes(double bytes);

// Whether this CPU's bfloat16 matrix products accumulate in float32 (oneDNN on AVX512-BF16 / AMX and
// the like). Without it LibTorch's CPU fallback accumulates in bfloat16, and a bf16 U-Net drifts about
// 10 % from float32 instead of 1–2 %. Measured once, on a small product.
bool cpu_bf16_accumulates_in_fp32();

}  // namespace haar
