// Strand VAE speed: decoding throughput of the fast (MLP) and reference (SIREN) decoders on 100k
// strands, batched, side by side in one run; and the time of one training step of the cpu preset.
#include <spdlog/spdlog.h>

#include <chrono>
#include <cstdio>

#include "haar/core/app.h"
#include "haar/core/runtime.h"
#include "haar/models/strand_loss.h"
#include "haar/models/strand_vae.h"

using namespace haar;

namespace {

double seconds_since(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

double decode_rate(StrandVAE& vae, std::int64_t strands, std::int64_t chunk) {
  torch::InferenceMode guard;
  vae->eval();
  const torch::Tensor z = torch::randn({strands, vae->options().latent});
  vae->decode(z.slice(0, 0, std::min(chunk, strands)));  // warm-up
  const auto t0 = std::chrono::steady_clock::now();
  for (std::int64_t s = 0; s < strands; s += chunk) vae->decode(z.slice(0, s, std::min(strands, s + chunk)));
  return static_cast<double>(strands) / seconds_since(t0);
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"bench_vae: strand VAE decoding throughput and training-step time"};
  CommonOptions common;
  add_common_options(app, common);
  std::int64_t strands = 100000, chunk = 8192, siren_strands = 5000;
  int batch = 256, steps = 20;
  app.add_option("--strands", strands, "Strands decoded by the MLP decoder")->capture_default_str();
  app.add_option("--siren-strands", siren_strands, "Strands decoded by the SIREN (slow; rate extrapolates)")->capture_default_str();
  app.add_option("--chunk", chunk, "Decoding batch")->capture_default_str();
  app.add_option("--batch", batch, "Training batch")->capture_default_str();
  app.add_option("--steps", steps, "Timed training steps")->capture_default_str();
  return run_app(app, argc, argv, [&] {
    apply_common_options(common);
    torch::manual_seed(0);
    StrandVAEOptions mlp;
    StrandVAEOptions siren = mlp;
    siren.decoder = "siren";
    StrandVAE fast(mlp), ref(siren);
    const double r_mlp = decode_rate(fast, strands, chunk);
    const double r_siren = decode_rate(ref, siren_strands, std::min(chunk, std::int64_t{2048}));
    std::printf("decode mlp   %10.0f strands/s  (100k strands in %.3f s)\n", r_mlp, 100000.0 / r_mlp);
    std::printf("decode siren %10.0f strands/s  (100k strands in %.1f s)\n", r_siren, 100000.0 / r_siren);
    std::printf("mlp / siren  %10.1fx\n", r_mlp / r_siren);

    torch::optim::AdamW opt(fast->parameters(), torch::optim::AdamWOptions(1e-3));
    fast->train();
    const torch::Tensor x = torch::randn({batch, 100, 3}).cumsum(1) * 0.003;
    const auto step = [&] {
      opt.zero_grad();
      const auto out = fast->forward(x, true);
      strand_vae_loss(out.recon * 10.0, x * 10.0, out.mu, out.logvar, {}, 100).at("loss").backward();
      opt.step();
    };
    step();
    const auto t0 = std::chrono::steady_clock::now();
    for (int i = 0; i < steps; ++i) step();
    const double per_step = seconds_since(t0) / steps;
    std::printf("train step (conv+mlp, batch %d) %.1f ms\n", batch, 1000.0 * per_step);
    std::printf("{\"bench\":\"vae\",\"threads\":%d,\"decode_mlp_strands_per_s\":%.0f,\"decode_siren_strands_per_s\":%.0f,"
                "\"train_step_ms\":%.2f,\"torch\":\"%s\"}\n",
                torch::get_num_threads(), r_mlp, r_siren, 1000.0 * per_step, torch_version().c_str());
    return 0;
  });
}
