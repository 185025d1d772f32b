// Throughput of the kernels a paper-config U-Net forward is made of, at batch 2 (one CFG pair) on 32×32
// latents: its 3×3 and 1×1 convolutions as the U-Net runs them (bf16 pre-packed, fp32 dense) and its
// linear layers' matmuls, against a 2048³ matmul as this host's ceiling. It tells how much of a forward
// is arithmetic at the machine's rate, and so how far any rewrite of the rest could take it.
#include <cstdio>
#include <functional>

#include "bench_util.h"
#include "haar/core/app.h"
#include "haar/core/runtime.h"
#include "haar/models/packed_conv.h"

using namespace haar;
using namespace haar::bench;

int main(int argc, char** argv) {
  CLI::App app{"bench_kernels: GFLOP/s of the paper U-Net's convolutions and matmuls, fp32 vs bf16"};
  CommonOptions common;
  add_common_options(app, common);
  int runs = 7;
  app.add_option("--runs", runs, "Timed runs per kernel (median, after a warm-up)")->capture_default_str();
  return run_app(app, argc, argv, [&] {
    apply_common_options(common);
    keep_freed_memory();
    torch::InferenceMode guard;
    struct Conv {
      int in, out, kernel, size;
    };
    // Per level of channel_mult (1, 2, 4, 4) × 320: ResBlock convolutions, their concatenated-skip inputs on
    // the way up, and the transformers' 1×1 projections.
    const std::vector<Conv> convs = {{320, 320, 3, 32},  {960, 320, 3, 32},  {640, 640, 3, 16},  {1280, 640, 3, 16}, {1280, 1280, 3, 8},
                                     {2560, 1280, 3, 8}, {1280, 1280, 3, 4}, {2560, 1280, 3, 4}, {320, 320, 1, 32},  {1280, 1280, 1, 8}};
    std::printf("%-34s %10s %10s %10s %10s\n", "kernel (batch 2)", "fp32 ms", "GFLOP/s", "bf16 ms", "GFLOP/s");
    // One row: `prepare(dtype)` sets a kernel up in fp32 and in bf16 and returns the call to time (median).
    const auto row = [&](const std::string& name, double flops, const std::function<std::function<void()>(torch::Dtype)>& prepare) {
      double t[2];
      for (int i = 0; i < 2; ++i) t[i] = median_time(runs, prepare(i ? torch::kBFloat16 : torch::kFloat));
      std::printf("%-34s %10.2f %10.0f %10.2f %10.0f\n", name.c_str(), 1e3 * t[0], flops / t[0] / 1e9, 1e3 * t[1], flops / t[1] / 1e9);
    };
    for (const Conv& c : convs) {
      PackedConv2d conv(c.in, c.out, c.kernel);
      const std::string name = "conv " + std::to_string(c.in) + "->" + std::to_string(c.out) + " " + std::to_string(c.kernel) + "x" +
                               std::to_string(c.kernel) + " at " + std::to_string(c.size) + "x" + std::to_string(c.size);
      row(name, 2.0 * 2 * c.in * c.out * c.kernel * c.kernel * c.size * c.size, [&](torch::Dtype d) {
        conv->to(d);
        conv->set_packing(d == torch::kBFloat16);  // as UNetImpl::set_precision
        const torch::Tensor x = torch::randn({2, c.in, c.size, c.size}).to(d);
        return std::function<void()>([conv, x]() mutable { conv->forward(x); });
      });
    }
    struct Mm {
      int m, n, k;
      const char* what;
    };
    const std::vector<Mm> mms = {{2048, 320, 320, "attention projection at 32x32"}, {2048, 2560, 320, "GEGLU in at 32x32"},
                                 {2048, 320, 1280, "feed-forward out at 32x32"},    {128, 10240, 1280, "GEGLU in at 8x8"},
                                 {2048, 2048, 2048, "2048^3 (host ceiling)"}};
    for (const Mm& m : mms)
      row(std::string("mm ") + m.what, 2.0 * m.m * m.n * m.k, [&](torch::Dtype d) {
        const torch::Tensor a = torch::randn({m.m, m.k}).to(d), b = torch::randn({m.k, m.n}).to(d);
        return std::function<void()>([a, b] { torch::mm(a, b); });
      });
    return 0;
  });
}
