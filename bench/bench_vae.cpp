// Strand VAE speed: decoding throughput of the fast (MLP), reference (SIREN) and linear (PCA) decoders on 100k
// strands, batched, side by side in one run; and the time of one training step of the cpu preset. With a
// trained VAE and a latent store of it (--vae, --latents): the MLP decoder in fp32 against bf16
// (`--precision bf16` of the inference tools) on real latents, time and point error.
#include <spdlog/spdlog.h>

#include <chrono>
#include <cstdio>

#include "bench_util.h"
#include "haar/core/app.h"
#include "haar/core/error.h"
#include "haar/core/runtime.h"
#include "haar/data/latent_store.h"
#include "haar/models/strand_loss.h"
#include "haar/models/strand_vae.h"

using namespace haar;
using namespace haar::bench;

namespace {

double decode_rate(StrandVAE& vae, std::int64_t strands, std::int64_t chunk) {
  torch::InferenceMode guard;
  vae->eval();
  const torch::Tensor z = torch::randn({strands, vae->options().latent});
  vae->decode(z.slice(0, 0, std::min(chunk, strands)));  // warm-up
  const auto t0 = std::chrono::steady_clock::now();
  for (std::int64_t s = 0; s < strands; s += chunk) vae->decode(z.slice(0, s, std::min(strands, s + chunk)));
  return static_cast<double>(strands) / since(t0);
}

// Trains conv + `decoder` for `steps` AdamW steps on the same batches, then returns the mean point error
// (mm) of decode(μ) on `val`: an equal-budget accuracy comparison of the decoders.
double quick_train_error(const std::string& decoder, const torch::Tensor& train, const torch::Tensor& val, int steps,
                         int batch) {
  torch::manual_seed(1);
  StrandVAEOptions o;
  o.decoder = decoder;
  StrandVAE vae(o);
  torch::optim::AdamW opt(vae->parameters(), torch::optim::AdamWOptions(1e-3).weight_decay(1e-4));
  StrandLossWeights w;
  w.curvature = 0.001;
  w.direction = 0.05;
  vae->train();
  for (int step = 0; step < steps; ++step) {
    torch::manual_seed(1000 + step);
    const torch::Tensor x = train.index_select(0, torch::randint(train.size(0), {batch}, torch::kLong));
    opt.zero_grad();
    const auto out = vae->forward(x, torch::randn({x.size(0), o.latent}));
    strand_vae_loss(out.recon * o.input_scale, x * o.input_scale, out.mu, out.logvar, w, step).at("loss").backward();
    torch::nn::utils::clip_grad_norm_(vae->parameters(), 1.0);
    opt.step();
  }
  torch::NoGradGuard no_grad;
  vae->eval();
  return (vae->decode(vae->encode(val).first) - val).norm(2, 2).slice(1, 1).mean().item<double>() * 1000.0;
}

// The first `strands` latents of a store (every map's in-scalp texels, in order), [N, latent].
torch::Tensor store_latents(const std::string& path, std::int64_t strands) {
  const LatentStore store(path);
  std::vector<torch::Tensor> parts;
  std::int64_t n = 0;
  for (std::size_t i = 0; i < store.size() && n < strands; ++i) {
    const auto m = store.map(i);
    parts.push_back(m.latents.reshape({m.latents.size(0), -1}).t().index({m.mask.reshape({-1}).to(torch::kBool)}).to(torch::kFloat));
    n += parts.back().size(0);
  }
  return torch::cat(parts).slice(0, 0, strands).contiguous();
}

// fp32 against bf16 decoding of the same latents with a trained mlp decoder.
void compare_bf16(const std::string& vae_path, const std::string& latents, std::int64_t strands, std::int64_t chunk) {
  torch::InferenceMode guard;
  const torch::Tensor z = store_latents(latents, strands);
  const auto decode_all = [&](StrandVAE& vae, double& seconds) {
    vae->decode(z.slice(0, 0, std::min(chunk, z.size(0))));  // warm-up
    const auto t0 = std::chrono::steady_clock::now();
    std::vector<torch::Tensor> out;
    for (const torch::Tensor& c : z.split(chunk)) out.push_back(vae->decode(c));
    seconds = since(t0);
    return torch::cat(out);
  };
  StrandVAE fp32 = load_strand_vae(vae_path), bf16 = load_strand_vae(vae_path);
  fp32->eval();
  bf16->eval();
  bf16->set_decoder_precision(Precision::BF16);
  double t32 = 0, t16 = 0;
  const torch::Tensor a = decode_all(fp32, t32), b = decode_all(bf16, t16);
  const torch::Tensor err = (a - b).norm(2, -1).slice(1, 1) * 1000.0;  // mm, roots excluded (always 0)
  const double p95 = std::get<0>(err.flatten().kthvalue(static_cast<std::int64_t>(0.95 * static_cast<double>(err.numel())))).item<double>();
  std::printf("%lld real latents, %s decoder: fp32 %.3f s, bf16 %.3f s (%.2fx); bf16 point error mean %.3f mm, p95 %.3f, max %.3f, tips %.3f\n",
              static_cast<long long>(z.size(0)), fp32->options().decoder.c_str(), t32, t16, t32 / t16, err.mean().item<double>(), p95,
              err.max().item<double>(), err.select(1, -1).mean().item<double>());
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"bench_vae: strand VAE decoding throughput and training-step time"};
  CommonOptions common;
  add_common_options(app, common);
  std::int64_t strands = 100000, chunk = 8192, siren_strands = 5000;
  int batch = 256, steps = 20, compare_steps = 0;
  std::string pool_dir;
  app.add_option("--strands", strands, "Strands decoded by the MLP decoder")->capture_default_str();
  app.add_option("--siren-strands", siren_strands, "Strands decoded by the SIREN (slow; rate extrapolates)")->capture_default_str();
  app.add_option("--chunk", chunk, "Decoding batch")->capture_default_str();
  app.add_option("--batch", batch, "Training batch")->capture_default_str();
  app.add_option("--steps", steps, "Timed training steps")->capture_default_str();
  app.add_option("--compare-pool", pool_dir, "Run dir of train_vae (pool_train.pt, pool_val.pt): also train conv+mlp and "
                                            "conv+siren for --compare-steps on the same batches and compare held-out error");
  app.add_option("--compare-steps", compare_steps, "Training steps of the accuracy comparison")->capture_default_str();
  std::string vae_path, latents;
  app.add_option("--vae", vae_path, "A trained VAE (vae.safetensors): with --latents, also compare its decoder in fp32 and bf16");
  app.add_option("--latents", latents, "A latent store encoded with --vae (haar_data encode), e.g. out/data/synth_train.latents.h5");
  return run_app(app, argc, argv, [&] {
    apply_common_options(common);
    if (vae_path.empty() != latents.empty()) throw ConfigError("--vae and --latents go together: the store must be encoded with that VAE");
    torch::manual_seed(0);
    StrandVAEOptions mlp;
    StrandVAEOptions siren = mlp;
    siren.decoder = "siren";
    StrandVAEOptions pca = mlp;
    pca.encoder = pca.decoder = "pca";
    StrandVAE fast(mlp), ref(siren), linear(pca);
    const double r_mlp = decode_rate(fast, strands, chunk);
    const double r_pca = decode_rate(linear, strands, chunk);  // the speed does not depend on the fitted basis
    const double r_siren = decode_rate(ref, siren_strands, std::min(chunk, std::int64_t{2048}));
    std::printf("decode mlp   %10.0f strands/s  (100k strands in %.3f s)\n", r_mlp, 100000.0 / r_mlp);
    std::printf("decode siren %10.0f strands/s  (100k strands in %.1f s)\n", r_siren, 100000.0 / r_siren);
    std::printf("decode pca   %10.0f strands/s  (100k strands in %.3f s)\n", r_pca, 100000.0 / r_pca);
    std::printf("mlp / siren  %10.1fx\n", r_mlp / r_siren);

    torch::optim::AdamW opt(fast->parameters(), torch::optim::AdamWOptions(1e-3));
    fast->train();
    const torch::Tensor x = torch::randn({batch, 100, 3}).cumsum(1) * 0.003;
    const auto step = [&] {
      opt.zero_grad();
      const auto out = fast->forward(x, torch::randn({x.size(0), fast->options().latent}));
      strand_vae_loss(out.recon * 10.0, x * 10.0, out.mu, out.logvar, {}, 100).at("loss").backward();
      opt.step();
    };
    step();
    const auto t0 = std::chrono::steady_clock::now();
    for (int i = 0; i < steps; ++i) step();
    const double per_step = since(t0) / steps;
    std::printf("train step (conv+mlp, batch %d) %.1f ms\n", batch, 1000.0 * per_step);
    std::printf(
        "{\"bench\":\"vae\",\"threads\":%d,\"decode_mlp_strands_per_s\":%.0f,\"decode_siren_strands_per_s\":%.0f,\"decode_pca_strands_per_s\":%.0f,"
        "\"train_step_ms\":%.2f,\"torch\":\"%s\"}\n",
        torch::get_num_threads(), r_mlp, r_siren, r_pca, 1000.0 * per_step, torch_version().c_str());
    if (!vae_path.empty()) compare_bf16(vae_path, latents, strands, chunk);
    if (!pool_dir.empty() && compare_steps > 0) {
      std::vector<torch::Tensor> tr, va;
      torch::load(tr, pool_dir + "/pool_train.pt");
      torch::load(va, pool_dir + "/pool_val.pt");
      const torch::Tensor val = va.at(0).index_select(0, torch::linspace(0, va.at(0).size(0) - 1, 2000).to(torch::kLong));
      const double e_mlp = quick_train_error("mlp", tr.at(0), val, compare_steps, 64);
      const double e_siren = quick_train_error("siren", tr.at(0), val, compare_steps, 64);
      std::printf("equal budget (%d steps, batch 64): held-out mean error mlp %.3f mm, siren %.3f mm, mlp/siren %.2f\n",
                  compare_steps, e_mlp, e_siren, e_mlp / e_siren);
    }
    return 0;
  });
}
