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

TEST_CASE("prior mean: a fresh one starts at its mean map, and its loss averages like the denoising loss", "[diffusion][prior]") {
  torch::manual_seed(5);
  torch::NoGradGuard no_grad;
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

TEST_CASE("a model.yaml written before the redesign loads, and one that needs a removed option says so", "[diffusion][config]") {
  const std::string base =
      "unet: {in_channels: 4, out_channels: 4, model_channels: 32, channel_mult: [1, 2], attention_resolutions: [2], num_heads: 4, "
      "context_dim: 16, pooled_context: false, texel_mlp_words: 0}\ntext: {width: 16, layers: 1, heads: 2}\n";
  const auto config = [&](const std::string& rest) {
    return haar::read_diffusion_model_config(haar::ConfigReader::from_string(base + rest, "m.yaml"));
  };
  CHECK_NOTHROW(config("denoiser: {loss_metric: normalised}\nprior: {rank: 2, mode: guidance}\n"));
  CHECK_THROWS_WITH(config("denoiser: {loss_metric: latent}\n"), Catch::Contains("m.yaml") && Catch::Contains("denoiser.loss_metric") &&
                                                                     Catch::Contains("issue 37"));
  CHECK_THROWS_WITH(config("prior: {rank: 2, mode: centred}\n"), Catch::Contains("prior.mode") && Catch::Contains("issue 37"));
  // Written by this version, the keys are gone.
  const std::string yaml = haar::diffusion_model_yaml(config(""));
  for (const char* key : {"pooled_context", "texel_mlp_words", "loss_metric", "mode:"}) CHECK(yaml.find(key) == std::string::npos);
}
