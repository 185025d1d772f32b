// The raw ↔ normalised latent map: whitening gives covariance σ_d²·I on its own samples, the two
// directions are inverse, off-scalp texels stay zero, and the stored file round-trips.
#include <catch2/catch.hpp>

#include "haar/core/error.h"
#include "haar/diffusion/latent_normalizer.h"
#include "test_util.h"

namespace {

// Correlated, anisotropic samples [M, C] with a non-zero mean: x = g·L + μ.
torch::Tensor correlated_samples(std::int64_t M, std::int64_t C) {
  torch::manual_seed(3);
  const torch::Tensor L = torch::randn({C, C}) * torch::logspace(0, -3, C).view({C, 1});
  return torch::randn({M, C}).mm(L) + torch::linspace(-1, 2, C);
}

// [M, C] samples as latent maps [1, C, 1, M] (one row of texels).
torch::Tensor as_map(const torch::Tensor& s) { return s.t().unsqueeze(0).unsqueeze(2); }

}  // namespace

TEST_CASE("whitening gives covariance σ_d²·I and inverts exactly", "[latents]") {
  const std::int64_t C = 12, M = 4000;
  const torch::Tensor x = correlated_samples(M, C);
  const auto n = haar::LatentNormalizer::whiten(x, 0.5, 0.0);
  const torch::Tensor z = n.normalise(as_map(x), {}).squeeze(0).squeeze(1).t().to(torch::kDouble);  // [M, C]
  const torch::Tensor zc = z - z.mean(0);
  const torch::Tensor cov = zc.t().mm(zc) / static_cast<double>(M - 1);
  CHECK(z.mean(0).abs().max().item<double>() < 1e-3);
  CHECK((cov - torch::eye(C, torch::kDouble) * 0.25).abs().max().item<double>() < 2e-3);
  const torch::Tensor back = n.denormalise(n.normalise(as_map(x), {}), {});
  CHECK((back - as_map(x)).abs().max().item<float>() < 1e-3);
}

TEST_CASE("the eigenvalue floor bounds the amplification of near-null directions", "[latents]") {
  const std::int64_t C = 8;
  torch::Tensor x = correlated_samples(2000, C);
  x.select(1, 0).fill_(0.25);  // a constant channel: a zero eigenvalue
  const auto n = haar::LatentNormalizer::whiten(x, 0.5, 1e-4);
  CHECK(torch::isfinite(n.forward).all().item<bool>());
  const double gain = torch::linalg_matrix_norm(n.forward, 2).item<double>();
  const double lmax = torch::linalg_eigvalsh(x.to(torch::kDouble).t().cov()).max().item<double>();
  CHECK(gain <= 0.5 / std::sqrt(1e-4 * lmax) * 1.01);
}

TEST_CASE("scale mode multiplies, and the mask zeroes off-scalp texels", "[latents]") {
  const auto n = haar::LatentNormalizer::scale(3, 0.25);
  const torch::Tensor raw = torch::randn({2, 3, 4, 4});
  torch::Tensor mask = torch::ones({4, 4}, torch::kBool);
  mask[0][1] = false;
  const torch::Tensor z = n.normalise(raw, mask);
  CHECK((z.select(2, 1) - raw.select(2, 1) * 0.25).abs().max().item<float>() < 1e-6);
  CHECK(z.index({torch::indexing::Slice(), torch::indexing::Slice(), 0, 1}).abs().max().item<float>() == 0.f);
  const torch::Tensor b = n.denormalise(z, mask.view({1, 1, 4, 4}));
  CHECK((b.select(2, 2) - raw.select(2, 2)).abs().max().item<float>() < 1e-6);
  CHECK_THROWS_AS(n.normalise(torch::zeros({2, 5, 4, 4}), mask), haar::ShapeError);
  CHECK_THROWS_AS(haar::LatentNormalizer::scale(3, 0.0), haar::ShapeError);
  CHECK_THROWS_AS(haar::LatentNormalizer::whiten(torch::zeros({5, 3}), 0.5, 0.0), haar::ShapeError);
}

TEST_CASE("latents.safetensors round-trips and refuses a wrong channel count", "[latents]") {
  const auto dir = haar::testing::test_dir("latent_normalizer");
  const auto n = haar::LatentNormalizer::whiten(correlated_samples(500, 6), 0.5, 1e-4);
  n.save(dir / "latents.safetensors");
  const auto m = haar::LatentNormalizer::load(dir / "latents.safetensors", 6);
  CHECK(torch::equal(m.forward, n.forward));
  CHECK(torch::equal(m.inverse, n.inverse));
  CHECK(torch::equal(m.mean, n.mean));
  CHECK_THROWS_AS(haar::LatentNormalizer::load(dir / "latents.safetensors", 7), haar::IoError);
}
