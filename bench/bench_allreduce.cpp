// The gradient all-reduce of data-parallel training at the paper's size: as many float32 values as the
// U-Net of configs/diffusion/paper.yaml has parameters (860 M), in buckets of --bucket-mb, all started
// before any is waited for (as GradientBuckets does at the end of backward), between the ranks of a
// launcher: Gloo for --device cpu, NCCL for --device cuda.
//   build/haar_launch -n 2 -- build/bench_allreduce [--bucket-mb 25] [--runs 3]
#include <spdlog/spdlog.h>

#include <algorithm>

#include "bench_util.h"
#include "haar/core/app.h"
#include "haar/core/config.h"
#include "haar/core/error.h"
#include "haar/core/paths.h"
#include "haar/core/runtime.h"
#include "haar/models/unet.h"
#include "haar/train/process_group.h"

using namespace haar;
using namespace haar::bench;

int main(int argc, char** argv) {
  CLI::App app{"bench_allreduce: time of the gradient all-reduce of the paper's U-Net between data-parallel ranks"};
  CommonOptions common;
  add_common_options(app, common);
  double bucket_mb = 25;
  int runs = 3;
  std::string config = (config_dir() / "diffusion" / "paper.yaml").string();
  app.add_option("--bucket-mb", bucket_mb, "Bucket size (train.bucket_mb)")->capture_default_str()->check(CLI::Range(0.01, 4096.0));
  app.add_option("--runs", runs, "Timed all-reduces (median reported), after one warm-up")->capture_default_str()->check(CLI::Range(1, 100));
  app.add_option("--config", config, "Diffusion config whose U-Net sets the size")->capture_default_str();
  return run_app(app, argc, argv, [&] {
    apply_common_options(common);
    const auto env = launch_environment();
    if (!env) throw ConfigError("bench_allreduce: run it under a launcher: build/haar_launch -n 2 -- build/bench_allreduce");
    torch::Device device(select_device(common.device));
    if (device.is_cuda() && !device.has_index()) device = torch::Device(torch::kCUDA, static_cast<c10::DeviceIndex>(env->local_rank));
    ConfigReader root = ConfigReader::from_file(config);
    const std::int64_t count = unet_parameter_count(read_unet_options(root.section("model", true).section("unet")));
    ProcessGroup group(*env, device, std::chrono::minutes(10), "bench_allreduce " + std::to_string(count));
    torch::Tensor flat = torch::ones({count}, torch::TensorOptions().device(device));
    const std::int64_t per_bucket = std::max<std::int64_t>(1, static_cast<std::int64_t>(bucket_mb * 1024 * 1024 / 4));
    std::vector<torch::Tensor> buckets;
    for (std::int64_t s = 0; s < count; s += per_bucket) buckets.push_back(flat.narrow(0, s, std::min(per_bucket, count - s)));
    std::vector<double> times;
    for (int run = 0; run <= runs; ++run) {
      group.barrier("the start barrier");
      const auto t0 = Clock::now();
      std::vector<c10::intrusive_ptr<c10d::Work>> works;
      for (torch::Tensor& b : buckets) works.push_back(group.all_reduce_async(b));
      for (const auto& w : works) group.wait(w, "the all-reduce");
      if (run > 0) times.push_back(since(t0));
    }
    std::sort(times.begin(), times.end());
    const double t = times[times.size() / 2], bytes = 4.0 * static_cast<double>(count), n = group.size();
    if (group.is_main())
      std::printf("| %s | %d | %.0f M | %zu × %g MB | %.2f s | %.2f GB/s | %.2f GB/s |\n", group.backend_name(), group.size(),
                  static_cast<double>(count) / 1e6, buckets.size(), bucket_mb, t, bytes / t / 1e9, 2.0 * (n - 1) / n * bytes / t / 1e9);
    return 0;
  });
}
