// EDM formulas against the reference numbers (haar-python-reference.md §11).
#include <torch/torch.h>

#include <catch2/catch.hpp>

#include "haar/core/edm.h"

using namespace haar::edm;

TEST_CASE("EDM preconditioning and soft-min-SNR match the reference table", "[diffusion][edm]") {
  struct Row {
    double sigma, skip, out, in, w, w_x0;
  };
  const Row rows[] = {{0.01, 0.9996, 0.009998, 1.9996, 3.997e-4, 3.998},
                      {0.5, 0.5, 0.35355, 1.41421, 0.25, 2},
                      {1, 0.2, 0.44721, 0.89443, 0.16, 0.8},
                      {80, 3.906e-5, 0.49999, 0.0125, 3.906e-5, 1.562e-4}};
  for (const Row& r : rows) {
    INFO("sigma " << r.sigma);
    CHECK(c_skip(r.sigma, 0.5) == Approx(r.skip).epsilon(2e-4));
    CHECK(c_out(r.sigma, 0.5) == Approx(r.out).epsilon(2e-4));
    CHECK(c_in(r.sigma, 0.5) == Approx(r.in).epsilon(2e-4));
    const double w = loss_weight(r.sigma, 0.5, Weighting::SoftMinSnr);
    CHECK(w == Approx(r.w).epsilon(2e-3));
    CHECK(w / (c_out(r.sigma, 0.5) * c_out(r.sigma, 0.5)) == Approx(r.w_x0).epsilon(2e-3));
  }
  CHECK(c_noise(0.7, NoiseEmbedding::RawSigma) == 0.7);
  CHECK(c_noise(std::exp(2.0), NoiseEmbedding::QuarterLogSigma) == Approx(0.5));
  // min-SNR-γ caps the SNR weight at γ; uniform is EDM's λ = 1/c_out² in F space.
  CHECK(loss_weight(0.01, 0.5, Weighting::MinSnr, 5.0) < loss_weight(0.01, 0.5, Weighting::Snr));
  CHECK(loss_weight(10.0, 0.5, Weighting::MinSnr, 5.0) == Approx(loss_weight(10.0, 0.5, Weighting::Snr)));
  CHECK(loss_weight(3.0, 0.5, Weighting::Uniform) == 1.0);
}

TEST_CASE("Karras sigmas and ancestral steps match the reference", "[diffusion][edm]") {
  const auto s = karras_sigmas(50, 0.01, 80.0, 7.0);
  REQUIRE(s.size() == 51);
  const double first[] = {80.0, 72.0936, 64.8667, 58.2698, 52.2565};
  for (int i = 0; i < 5; ++i) CHECK(s[static_cast<std::size_t>(i)] == Approx(first[i]).epsilon(1e-5));
  const double last[] = {0.03866, 0.02823, 0.02031, 0.01438, 0.01};
  for (int i = 0; i < 5; ++i) CHECK(s[static_cast<std::size_t>(45 + i)] == Approx(last[i]).epsilon(5e-4));  // 4 significant digits
  CHECK(s[50] == 0.0);
  const auto a0 = ancestral_step(s[0], s[1]);
  CHECK(a0.sigma_down == Approx(64.9686).epsilon(1e-5));
  CHECK(a0.sigma_up == Approx(31.2501).epsilon(1e-5));
  const auto a48 = ancestral_step(s[48], s[49]);
  CHECK(a48.sigma_down == Approx(0.006953).epsilon(3e-4));
  CHECK(a48.sigma_up == Approx(0.007187).epsilon(3e-4));
  const auto a49 = ancestral_step(s[49], s[50]);
  CHECK(a49.sigma_down == 0.0);
  CHECK(a49.sigma_up == 0.0);
}

TEST_CASE("training sigma quantiles match the reference", "[diffusion][edm]") {
  const std::pair<double, double> q[] = {{0, 1000},        {0.1, 3.1518},  {0.25, 1.2075}, {0.5, 0.50075},
                                         {0.75, 0.20791}, {0.9, 0.080089}, {1, 0.001}};
  for (const auto& [u, sigma] : q) {
    INFO("u " << u);
    CHECK(sigma_cosine_interpolated(u, 0.5) == Approx(sigma).epsilon(1e-4));
  }
  CHECK(sigma_log_normal(0.0) == Approx(std::exp(-1.2)));
}

TEST_CASE("the EDM formulas give the same numbers on a batch of σ as on each σ", "[diffusion][edm]") {
  // The denoiser, the trainer and the samplers run the tensor instantiation; the tables above check the scalar one.
  const std::vector<double> s = {0.002, 0.01, 0.3, 0.5, 1.0, 7.0, 80.0};
  const torch::Tensor t = torch::tensor(s, torch::kDouble);
  const auto agree = [&](const torch::Tensor& batch, const auto& scalar) {
    REQUIRE(batch.sizes() == t.sizes());
    for (std::size_t i = 0; i < s.size(); ++i) CHECK(batch[static_cast<std::int64_t>(i)].item<double>() == Approx(scalar(s[i])).epsilon(1e-12));
  };
  agree(c_skip(t, 0.5), [](double x) { return c_skip(x, 0.5); });
  agree(c_out(t, 0.5), [](double x) { return c_out(x, 0.5); });
  agree(c_in(t, 0.5), [](double x) { return c_in(x, 0.5); });
  agree(c_noise(t, NoiseEmbedding::QuarterLogSigma), [](double x) { return c_noise(x, NoiseEmbedding::QuarterLogSigma); });
  agree(c_noise(t, NoiseEmbedding::RawSigma), [](double x) { return x; });
  for (auto w : {Weighting::SoftMinSnr, Weighting::MinSnr, Weighting::Snr, Weighting::Uniform})
    agree(loss_weight(t, 0.5, w, 5.0), [w](double x) { return loss_weight(x, 0.5, w, 5.0); });
  const torch::Tensor u = torch::linspace(0, 1, 7, torch::kDouble);
  for (std::int64_t i = 0; i < 7; ++i) {
    const double ui = u[i].item<double>();
    CHECK(sigma_cosine_interpolated(u, 0.5)[i].item<double>() == Approx(sigma_cosine_interpolated(ui, 0.5)).epsilon(1e-12));
    CHECK(sigma_log_normal(u, -1.2, 1.2)[i].item<double>() == Approx(sigma_log_normal(ui, -1.2, 1.2)).epsilon(1e-12));
  }
  // CFG: 0 is unconditional, 1 conditional, above 1 extrapolates past the conditional estimate.
  CHECK(cfg(3.0, 1.0, 0.0) == 1.0);
  CHECK(cfg(3.0, 1.0, 1.0) == 3.0);
  CHECK(cfg(3.0, 1.0, 1.5) == 4.0);
  CHECK(torch::equal(cfg(torch::full({2}, 3.0), torch::ones({2}), 1.5), torch::full({2}, 4.0)));
}
