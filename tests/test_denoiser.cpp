// The EDM denoiser and its loss: the F-space loss equals the x0-space form of the reference, masks
// drop off-scalp texels, and an untrained U-Net (zero output) denoises to c_skip·x.
#include <catch2/catch.hpp>

#include "haar/core/config.h"
#include "haar/diffusion/denoiser.h"
#include "haar/diffusion/diffusion_model.h"
#include "torch_test_util.h"

namespace {

haar::UNetOptions tiny() { return haar::testing::tiny_unet_options(4, 8); }

}  // namespace

TEST_CASE("denoiser: zero network gives c_skip x, loss equals the x0-space form", "[diffusion][denoiser]") {
  torch::manual_seed(2);
  haar::UNet unet(tiny());
  torch::NoGradGuard no_grad;
  const torch::Tensor x = torch::randn({2, 4, 8, 8}), sigma = torch::tensor({0.3f, 4.f}), ctx = torch::randn({2, 1, 8});
  const haar::DenoiserOptions o;
  const torch::Tensor d0 = haar::denoise(*unet, x, sigma, ctx, {}, o);
  CHECK(torch::allclose(d0.select(0, 0), x.select(0, 0) * haar::edm::c_skip(0.3, 0.5), 1e-5, 1e-6));

  for (auto& p : unet->parameters()) p.normal_(0, 0.05);
  const torch::Tensor x0 = torch::randn({2, 4, 8, 8}), n = torch::randn({2, 4, 8, 8});
  const torch::Tensor mask = (torch::rand({2, 1, 8, 8}) > 0.3);
  const torch::Tensor loss = haar::denoiser_loss(*unet, x0, n, sigma, ctx, {}, mask, o);
  // Reference identity: ℓ_b = mean[(m ⊙ (D − x0))²] / (σ² + σ_d²) for soft-min-SNR.
  const torch::Tensor D = haar::denoise(*unet, x0 + sigma.view({-1, 1, 1, 1}) * n, sigma, ctx, {}, o);
  const torch::Tensor per = ((D - x0) * mask.to(torch::kFloat)).pow(2).flatten(1).mean(1) / (sigma.pow(2) + 0.25);
  CHECK(loss.item<double>() == Approx(per.mean().item<double>()).epsilon(1e-4));
  // Off-scalp texels add nothing to the loss (they still reach the network as input, as in the reference).
  CHECK(haar::denoiser_loss(*unet, x0, n, sigma, ctx, {}, torch::zeros_like(mask), o).item<double>() == 0.0);
  CHECK(haar::denoiser_loss(*unet, x0, n, sigma, ctx, {}, {}, o).item<double>() > loss.item<double>());

  // Every weighting is the scalar edm::loss_weight per sample, applied to the unweighted F-space error.
  haar::DenoiserOptions u;
  u.weighting = haar::edm::Weighting::Uniform;
  for (auto w : {haar::edm::Weighting::SoftMinSnr, haar::edm::Weighting::MinSnr, haar::edm::Weighting::Snr}) {
    haar::DenoiserOptions ow;
    ow.weighting = w;
    double expected = 0;
    for (int b = 0; b < 2; ++b) {
      const auto sl = [&](const torch::Tensor& t) { return t.slice(0, b, b + 1); };
      expected += haar::denoiser_loss(*unet, sl(x0), sl(n), sl(sigma), sl(ctx), {}, sl(mask), u).item<double>() *
                  haar::edm::loss_weight(sigma[b].item<double>(), 0.5, w, ow.min_snr_gamma) / 2;
    }
    CHECK(haar::denoiser_loss(*unet, x0, n, sigma, ctx, {}, mask, ow).item<double>() == Approx(expected).epsilon(1e-4));
  }
}

TEST_CASE("denoiser: a loss metric maps F − T per texel before squaring, and loss_metric latent sets it to A⁻¹·scale", "[diffusion][denoiser]") {
  torch::manual_seed(4);
  haar::UNet unet(tiny());
  torch::NoGradGuard no_grad;
  for (auto& p : unet->parameters()) p.normal_(0, 0.05);
  const torch::Tensor x0 = torch::randn({2, 4, 8, 8}), n = torch::randn({2, 4, 8, 8}), sigma = torch::tensor({0.3f, 4.f});
  const torch::Tensor ctx = torch::randn({2, 1, 8}), mask = (torch::rand({2, 1, 8, 8}) > 0.3);
  haar::DenoiserOptions o;
  const double plain = haar::denoiser_loss(*unet, x0, n, sigma, ctx, {}, mask, o).item<double>();
  o.metric = 2 * torch::eye(4);
  CHECK(haar::denoiser_loss(*unet, x0, n, sigma, ctx, {}, mask, o).item<double>() == Approx(4 * plain).epsilon(1e-5));
  o.metric = std::get<0>(torch::linalg_qr(torch::randn({4, 4})));  // a rotation of the channels keeps each texel's error
  CHECK(haar::denoiser_loss(*unet, x0, n, sigma, ctx, {}, mask, o).item<double>() == Approx(plain).epsilon(1e-5));
  o.metric = torch::diag(torch::tensor({1.f, 0.f, 0.f, 0.f}));  // channel 0 alone
  const double first = haar::denoiser_loss(*unet, x0, n, sigma, ctx, {}, mask, o).item<double>();
  CHECK(first > 0);
  CHECK(first < plain);

  // The config key: `latent` gives the network the whitening's inverse times the latent scale as its metric.
  const std::string base =
      "unet: {in_channels: 4, out_channels: 4, model_channels: 32, channel_mult: [1, 2], attention_resolutions: [2], num_heads: 4, "
      "context_dim: 16}\ntext: {width: 16, layers: 1, heads: 2}\n";
  const auto config = [&](const std::string& denoiser) {
    return haar::read_diffusion_model_config(haar::ConfigReader::from_string(base + denoiser, "m.yaml"));
  };
  const haar::DiffusionModelConfig c = config("denoiser: {loss_metric: latent}\n");
  CHECK(c.latent_loss_metric);
  CHECK(haar::diffusion_model_yaml(c).find("loss_metric: latent") != std::string::npos);
  CHECK_THROWS_WITH(haar::HaarDiffusion(c, 10), Catch::Contains("loss_metric") && Catch::Contains("latents.scale"));
  haar::DiffusionModelConfig m = c;
  m.latent_scale = 0.25;
  m.latents = haar::LatentNormalizer::whiten(torch::randn({500, 4}) * torch::tensor({3.f, 1.f, 0.5f, 0.1f}), 0.5, 1e-4);
  const haar::HaarDiffusion net(m, 10);
  CHECK(torch::allclose(net->config().denoiser.metric, m.latents.inverse * 0.25));
  CHECK(!haar::HaarDiffusion(config(""), 10)->config().denoiser.metric.defined());
  CHECK_THROWS_WITH(config("denoiser: {loss_metric: raw}\n"), Catch::Contains("m.yaml") && Catch::Contains("loss_metric"));
}

TEST_CASE("denoiser: with a data mean μ it is EDM's preconditioning centred on μ, and a fresh prior mean starts at its mean map",
          "[diffusion][denoiser]") {
  torch::manual_seed(5);
  haar::UNet unet(tiny());
  torch::NoGradGuard no_grad;
  const torch::Tensor x = torch::randn({2, 4, 8, 8}), sigma = torch::tensor({0.3f, 40.f}), ctx = torch::randn({2, 1, 8});
  const torch::Tensor mu = torch::randn({2, 4, 8, 8});
  const haar::DenoiserOptions o;
  // An untrained U-Net (zero output) is the exact posterior mean of x0 ~ N(μ, σ_d²): μ + c_skip·(x − μ).
  for (int b = 0; b < 2; ++b) {
    const double s = sigma[b].item<double>(), skip = haar::edm::c_skip(s, 0.5);
    const torch::Tensor d = haar::denoise(*unet, x, sigma, ctx, {}, o, mu).select(0, b);
    CHECK(torch::allclose(d, mu[b] + skip * (x[b] - mu[b]), 1e-5, 1e-5));
  }
  // With weights, D = μ + c_skip·(x − μ) + c_out·F(c_in·x): F reads x itself, as without a mean.
  for (auto& p : unet->parameters()) p.normal_(0, 0.05);
  const torch::Tensor plain = haar::denoise(*unet, x, sigma, ctx, {}, o);
  const torch::Tensor skip = (0.25 / (sigma.pow(2) + 0.25)).view({-1, 1, 1, 1});  // c_skip = σ_d² / (σ² + σ_d²)
  CHECK(torch::allclose(haar::denoise(*unet, x, sigma, ctx, {}, o, mu), plain + (1 - skip) * mu, 1e-5, 1e-5));
  // The loss is the x0-space form around the same D (soft-min-SNR: mean[(D − x0)²] / (σ² + σ_d²)).
  const torch::Tensor x0 = torch::randn({2, 4, 8, 8}), n = torch::randn({2, 4, 8, 8});
  const torch::Tensor D = haar::denoise(*unet, x0 + sigma.view({-1, 1, 1, 1}) * n, sigma, ctx, {}, o, mu);
  const torch::Tensor per = (D - x0).pow(2).flatten(1).mean(1) / (sigma.pow(2) + 0.25);
  CHECK(haar::denoiser_loss(*unet, x0, n, sigma, ctx, {}, {}, o, mu).item<double>() == Approx(per.mean().item<double>()).epsilon(1e-4));

  haar::PriorMeanOptions po;
  po.rank = 3;
  haar::PriorMean prior(po, 8, 4, 8);
  const torch::Tensor mean = torch::randn({4, 8, 8});
  prior->set_mean(mean);
  const torch::Tensor m = prior->forward(torch::randn({2, 5, 8}), torch::ones({2, 5}, torch::kBool));
  REQUIRE(m.sizes() == torch::IntArrayRef({2, 4, 8, 8}));
  CHECK(torch::equal(m[0], mean));
  CHECK(torch::equal(m[1], mean));
  CHECK_THROWS_WITH(prior->set_mean(torch::zeros({4, 4, 4})), Catch::Contains("[4, 8, 8]"));
  // Its loss averages over every element, off-scalp ones as zeros, like the denoising loss.
  const torch::Tensor mask = torch::zeros({2, 1, 8, 8}, torch::kBool).index_put_({torch::indexing::Slice(), 0, 0, 0}, true);
  const torch::Tensor target = torch::randn({2, 4, 8, 8});
  const double expected = (target - m).select(2, 0).select(2, 0).pow(2).sum().item<double>() / (2 * 4 * 64);
  CHECK(haar::prior_mean_loss(target, m, mask).item<double>() == Approx(expected).epsilon(1e-5));
}
