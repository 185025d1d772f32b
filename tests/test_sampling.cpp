// Samplers against a case with a known answer (Gaussian data, whose exact denoiser is linear), CFG's
// endpoints, per-sample seeding, the training σ densities and the tensor jitter of latent maps.
#include <catch2/catch.hpp>
#include <map>

#include "haar/core/error.h"
#include "haar/core/edm.h"
#include "haar/diffusion/sampling.h"
#include "haar/train/diffusion_training.h"

namespace {

// x0 ~ N(0, s²): the exact denoiser is E[x0 | x_σ] = x·s²/(s² + σ²).
haar::DenoiseFn gaussian_denoiser(double s) {
  return [s](const torch::Tensor& x, double sigma) { return x * (s * s / (s * s + sigma * sigma)); };
}

}  // namespace

TEST_CASE("samplers turn σ_max noise into the data distribution", "[sampling]") {
  const double s = 0.5;
  const std::vector<double> sigmas = haar::edm::karras_sigmas(50, 0.01, 80.0);
  // Output std for this schedule from the k-diffusion update formulas, iterated on the scalar gain (and
  // variance) in plain Python: the 1st-order methods undershoot s, the 2nd-order ones reach it.
  const std::map<std::string, double> expected = {{"euler_a", 0.448093}, {"euler", 0.473741}, {"heun", s}, {"dpmpp_2m", s}};
  for (const auto& [name, want] : expected) {
    SECTION(name) {
      torch::manual_seed(1);
      haar::SamplerOptions o;
      o.sampler = haar::sampler_from_string(name);
      const torch::Tensor x = torch::randn({16, 4, 32, 32}) * sigmas.front();
      int steps_seen = 0;
      const torch::Tensor y = haar::sample(gaussian_denoiser(s), x, sigmas, [&](int) { return torch::randn_like(x); }, o,
                                           [&](int, int) { ++steps_seen; });
      CHECK(steps_seen == 50);
      CHECK(y.std().item<double>() == Approx(want).epsilon(0.015));
      CHECK(std::abs(y.mean().item<double>()) < 0.02);
    }
  }
  CHECK(haar::evaluations_per_sample(haar::Sampler::Heun, 50) == 99);
  CHECK(haar::evaluations_per_sample(haar::Sampler::EulerAncestral, 50) == 50);
  CHECK_THROWS_AS(haar::sampler_from_string("ddim"), haar::ConfigError);
  CHECK_THROWS_AS(haar::sample(gaussian_denoiser(s), torch::zeros({1}), {1.0, 0.5}, {}, {}), haar::ShapeError);
}

TEST_CASE("deterministic samplers are deterministic, the ancestral one follows its noise", "[sampling]") {
  const std::vector<double> sigmas = haar::edm::karras_sigmas(10, 0.01, 80.0);
  const torch::Tensor x = torch::randn({2, 3, 4, 4}) * 80.0;
  haar::SamplerOptions o;
  o.sampler = haar::Sampler::Euler;
  const auto run = [&](std::uint64_t seed) {
    torch::manual_seed(seed);
    return haar::sample(gaussian_denoiser(0.5), x, sigmas, [&](int) { return torch::randn_like(x); }, o);
  };
  CHECK(torch::equal(run(1), run(2)));
  o.sampler = haar::Sampler::EulerAncestral;
  CHECK(torch::equal(run(1), run(1)));
  CHECK(!torch::equal(run(1), run(2)));
}

TEST_CASE("inversion follows the probability-flow ODE up, and Heun/Euler bring x0 back down", "[sampling]") {
  // For Gaussian data the ODE is solved by x(σ) = x0·√(s² + σ²)/s: the inverted state is known exactly.
  const double s = 0.5;
  const std::vector<double> sigmas = haar::edm::karras_sigmas(200, 0.01, 80.0);
  const torch::Tensor x0 = torch::randn({4, 3, 8, 8}) * s;
  int steps_seen = 0;
  const torch::Tensor xT = haar::invert(gaussian_denoiser(s), x0, sigmas, [&](int, int) { ++steps_seen; });
  CHECK(steps_seen == 199);
  // Each explicit Euler step up multiplies by 1 + (σ' − σ)(1 − g(σ))/σ, g = s²/(s² + σ²); together they
  // approach the exact gain (1.3 % short at 200 steps; stopping one step early would be 3.8 % short).
  double euler = 1;
  for (std::size_t i = sigmas.size() - 2; i > 0; --i) {
    const double sg = sigmas[i], g = s * s / (s * s + sg * sg);
    euler *= 1 + (sigmas[i - 1] - sg) * (1 - g) / sg;
  }
  const double exact = std::sqrt(s * s + 80.0 * 80.0) / s;
  const double gain = (xT.norm() / x0.norm()).item<double>();
  CHECK(gain == Approx(euler).epsilon(1e-4));
  CHECK(gain == Approx(exact).epsilon(0.02));
  for (haar::Sampler m : {haar::Sampler::Euler, haar::Sampler::Heun}) {
    haar::SamplerOptions o;
    o.sampler = m;
    const torch::Tensor back = haar::sample(gaussian_denoiser(s), xT, sigmas, {}, o);
    INFO(haar::to_string(m));
    CHECK(((back - x0).norm() / x0.norm()).item<double>() < 0.05);
  }
  CHECK_THROWS_AS(haar::invert(gaussian_denoiser(s), x0, {1.0, 0.5}), haar::ShapeError);
  CHECK_THROWS_AS(haar::invert(gaussian_denoiser(s), x0, {80.0, 0.0}), haar::ShapeError);  // one step: nothing to invert
}

TEST_CASE("classifier-free guidance: 0 is unconditional, 1 conditional, above 1 extrapolates", "[sampling]") {
  // [D_c; D_u] = [1; 0] for every input.
  const haar::PairDenoiseFn both = [](const torch::Tensor& x2, double) {
    const auto h = x2.size(0) / 2;
    return torch::cat({torch::ones_like(x2.slice(0, 0, h)), torch::zeros_like(x2.slice(0, h))});
  };
  const torch::Tensor x = torch::zeros({3, 2});
  CHECK(haar::classifier_free_guidance(both, 0.0)(x, 1.0).sum().item<double>() == 0.0);
  CHECK(haar::classifier_free_guidance(both, -2.0)(x, 1.0).sum().item<double>() == 0.0);
  CHECK(haar::classifier_free_guidance(both, 1.0)(x, 1.0).mean().item<double>() == 1.0);
  CHECK(haar::classifier_free_guidance(both, 1.5)(x, 1.0).mean().item<double>() == 1.5);
  CHECK(haar::classifier_free_guidance(both, 1.0)(x, 1.0).sizes() == x.sizes());
}

TEST_CASE("training σ densities match the reference quantiles", "[sampling]") {
  haar::DiffusionDataConfig d;  // cosine-interpolated, 1e-3 … 1e3
  const torch::Tensor u = torch::tensor({0.0, 0.1, 0.25, 0.5, 0.75, 0.9, 1.0}, torch::kDouble);
  const torch::Tensor s = haar::training_sigmas(u, d, 0.5);
  const std::vector<double> want = {1000, 3.1518, 1.2075, 0.50075, 0.20791, 0.080089, 0.001};
  for (std::size_t i = 0; i < want.size(); ++i) {
    CHECK(s[static_cast<std::int64_t>(i)].item<double>() == Approx(want[i]).epsilon(2e-4));
    CHECK(s[static_cast<std::int64_t>(i)].item<double>() ==
          Approx(haar::edm::sigma_cosine_interpolated(u[static_cast<std::int64_t>(i)].item<double>(), 0.5)).epsilon(1e-5));
  }
  d.sigma_density = haar::SigmaDensity::LogNormal;
  // The median of the log-normal is exp(p_mean); its 84th percentile exp(p_mean + p_std).
  CHECK(haar::training_sigmas(torch::tensor({0.5}), d, 0.5).item<double>() == Approx(std::exp(-1.2)).epsilon(1e-5));
  CHECK(haar::training_sigmas(torch::tensor({0.8413447460685429}), d, 0.5).item<double>() == Approx(1.0).epsilon(1e-4));
}

TEST_CASE("jitter_maps picks one texel per cell, as the reference's stratified jitter", "[sampling]") {
  const int T = 8, P = 4, k = 2;
  // Channel 0 holds the texel index, channel 1 its negative.
  const torch::Tensor idx = torch::arange(T * T, torch::kFloat).view({T, T});
  const torch::Tensor maps = torch::stack({idx, -idx}).unsqueeze(0).repeat({2, 1, 1, 1});
  torch::Tensor mask = torch::ones({T, T}, torch::kBool);
  mask[0][1] = false;
  torch::Tensor offsets = torch::randint(k * k, {2, P, P}, torch::kLong);
  offsets[0][0][0] = 1;  // cell (0, 0), offset 1 → texel (0, 1), off the mask
  offsets[1][0][0] = 0;
  const auto [lat, m] = haar::jitter_maps(maps, mask, offsets, P);
  REQUIRE(lat.sizes() == torch::IntArrayRef({2, 2, P, P}));
  REQUIRE(m.sizes() == torch::IntArrayRef({2, 1, P, P}));
  for (int b = 0; b < 2; ++b)
    for (int a = 0; a < P; ++a)
      for (int c = 0; c < P; ++c) {
        const auto o = offsets[b][a][c].item<std::int64_t>();
        const auto texel = (a * k + o / k) * T + c * k + o % k;
        CHECK(lat[b][0][a][c].item<float>() == static_cast<float>(texel));
        CHECK(lat[b][1][a][c].item<float>() == -static_cast<float>(texel));
      }
  CHECK(!m[0][0][0][0].item<bool>());
  CHECK(m[1][0][0][0].item<bool>());
  CHECK_THROWS_AS(haar::jitter_maps(maps, mask, offsets, 3), haar::ShapeError);
}
