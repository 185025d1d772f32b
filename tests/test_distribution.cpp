// Distribution metrics on hand-made sets whose answers are known: two draws from one distribution give
// 1-NNA ≈ 0.5, a copy of the reference gives 1-NNA 0 and COV 1 (memorisation), separated sets give 1.
#include <catch2/catch.hpp>

#include "haar/core/error.h"
#include "haar/eval/distribution.h"

namespace {

haar::DistributionMetrics metrics_of(const torch::Tensor& s, const torch::Tensor& r) {
  const auto ones = [](const torch::Tensor& x) { return torch::ones({x.size(0), x.size(1)}, torch::kBool); };
  return haar::distribution_metrics(haar::texel_distances(s, ones(s), r, ones(r)), haar::texel_distances(s, ones(s), s, ones(s)),
                                    haar::texel_distances(r, ones(r), r, ones(r)));
}

}  // namespace

TEST_CASE("1-NNA, COV and MMD on sets with known answers", "[eval]") {
  torch::manual_seed(5);
  const torch::Tensor r = torch::randn({200, 4, 3});
  SECTION("two independent draws of one distribution") {
    const auto m = metrics_of(torch::randn({200, 4, 3}), r);
    CHECK(m.nna == Approx(0.5).margin(0.08));
    CHECK(m.cov > 0.4);
    CHECK(m.generated == 200);
  }
  SECTION("a copy of the reference: memorisation") {
    const auto m = metrics_of(r.clone(), r);
    CHECK(m.nna == 0.0);
    CHECK(m.cov == 1.0);
    CHECK(m.mmd == 0.0);
  }
  SECTION("well-separated sets") {
    const auto m = metrics_of(torch::randn({200, 4, 3}) + 100.0, r);
    CHECK(m.nna == 1.0);
    CHECK(m.mmd > 100.0);
    CHECK(m.cov < 0.2);  // every sample's nearest reference is one of a few extremes
  }
  CHECK_THROWS_AS(haar::distribution_metrics(torch::zeros({3, 2}), torch::zeros({3, 3}), torch::zeros({3, 3})), haar::ShapeError);
}

TEST_CASE("texel distances average over commonly valid texels only", "[eval]") {
  torch::Tensor a = torch::zeros({1, 3, 2}), b = torch::zeros({2, 3, 2});
  b[0][0][0] = 3.0;   // texel 0 differs by 3
  b[0][2][0] = 100;   // texel 2 is invalid in a
  b[1][1][1] = 4.0;
  const torch::Tensor ma = torch::tensor({true, true, false}).view({1, 3});
  const torch::Tensor mb = torch::tensor({true, true, true, false, false, true}).view({2, 3});
  const torch::Tensor d = haar::texel_distances(a, ma, b, mb);
  CHECK(d[0][0].item<double>() == Approx(1.5));           // (3 + 0) / 2
  CHECK(std::isinf(d[0][1].item<double>()));              // no common texel
  CHECK_THROWS_AS(haar::texel_distances(a, ma, torch::zeros({2, 3, 5}), mb), haar::ShapeError);
}
