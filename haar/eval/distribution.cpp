#include "haar/eval/distribution.h"

#include <limits>

#include "haar/core/error.h"
#include "haar/core/shape_string.h"

namespace haar {

DistributionMetrics distribution_metrics(const torch::Tensor& d_sr, const torch::Tensor& d_ss, const torch::Tensor& d_rr) {
  const std::int64_t S = d_sr.size(0), R = d_sr.size(1);
  if (d_sr.dim() != 2 || d_ss.sizes() != torch::IntArrayRef{S, S} || d_rr.sizes() != torch::IntArrayRef{R, R} || S < 2 || R < 2)
    throw ShapeError("distribution_metrics: need d_sr [S, R], d_ss [S, S], d_rr [R, R] with S, R ≥ 2; got " + shape_string(d_sr) +
                     ", " + shape_string(d_ss) + ", " + shape_string(d_rr));
  const torch::Tensor sr = d_sr.to(torch::kDouble);
  DistributionMetrics m;
  m.generated = S;
  m.reference = R;
  m.mmd = std::get<0>(sr.min(0)).mean().item<double>();
  m.cov = static_cast<double>(std::get<0>(torch::_unique(std::get<1>(sr.min(1)))).numel()) / static_cast<double>(R);
  // 1-NN over S ∪ R with the sample itself excluded; label 0 = generated, 1 = reference.
  const torch::Tensor ss = d_ss.to(torch::kDouble).clone().fill_diagonal_(std::numeric_limits<double>::infinity());
  const torch::Tensor rr = d_rr.to(torch::kDouble).clone().fill_diagonal_(std::numeric_limits<double>::infinity());
  const torch::Tensor all = torch::cat({torch::cat({ss, sr}, 1), torch::cat({sr.t(), rr}, 1)}, 0);
  const torch::Tensor label = torch::cat({torch::zeros({S}, torch::kLong), torch::ones({R}, torch::kLong)});
  const torch::Tensor correct = (label.index({std::get<1>(all.min(1))}) == label).to(torch::kDouble);
  m.nna = correct.mean().item<double>();
  m.nna_generated = correct.slice(0, 0, S).mean().item<double>();
  m.nna_reference = correct.slice(0, S).mean().item<double>();
  return m;
}

torch::Tensor texel_distances(const torch::Tensor& a, const torch::Tensor& mask_a, const torch::Tensor& b, const torch::Tensor& mask_b) {
  if (a.dim() != 3 || b.dim() != 3 || a.size(1) != b.size(1) || a.size(2) != b.size(2) || mask_a.sizes() != a.sizes().slice(0, 2) ||
      mask_b.sizes() != b.sizes().slice(0, 2))
    throw ShapeError("texel_distances: need a [Na, K, F], b [Nb, K, F] and masks [N, K]; got " + shape_string(a) + ", " +
                     shape_string(b) + ", " + shape_string(mask_a) + ", " + shape_string(mask_b));
  const torch::Tensor ma = mask_a.to(torch::kFloat), mb = mask_b.to(torch::kFloat);
  std::vector<torch::Tensor> rows;
  for (std::int64_t i = 0; i < a.size(0); ++i) {
    const torch::Tensor per_texel = (b - a[i].unsqueeze(0)).norm(2, 2);  // [Nb, K]
    const torch::Tensor w = mb * ma[i].unsqueeze(0);
    const torch::Tensor n = w.sum(1);
    rows.push_back(torch::where(n > 0, (per_texel * w).sum(1) / n.clamp_min(1), torch::full_like(n, std::numeric_limits<float>::infinity())));
  }
  return torch::stack(rows).to(torch::kDouble);
}

}  // namespace haar
