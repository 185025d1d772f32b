#pragma once
// Distribution metrics between a generated set S and a reference set R (PointFlow / LION protocol,
// field-survey §4.1), from pairwise distance matrices:
//   MMD   = mean over r ∈ R of min_s d(s, r)                       (fidelity; lower is better)
//   COV   = |{argmin_r d(s, r) : s ∈ S}| / |R|                      (coverage; higher is better)
//   1-NNA = accuracy of the leave-one-out 1-NN classifier over S ∪ R  (0.5 ideal; 1 = separable;
//           well below 0.5 = S copies R, memorisation)
// Hairstyles live on one UV grid, so a distance is a mean over commonly valid texels.
#include <torch/torch.h>

namespace haar {

struct DistributionMetrics {
  double mmd = 0, cov = 0, nna = 0;
  double nna_generated = 0, nna_reference = 0;  // accuracy on each side
  std::int64_t generated = 0, reference = 0;
};

// d_sr [|S|, |R|], d_ss [|S|, |S|], d_rr [|R|, |R|] (diagonals are ignored).
DistributionMetrics distribution_metrics(const torch::Tensor& d_sr, const torch::Tensor& d_ss, const torch::Tensor& d_rr);

// Mean over texels valid in both items of the per-texel L2 distance: a [Na, K, F], mask_a [Na, K] bool,
// b [Nb, K, F], mask_b [Nb, K]. Returns [Na, Nb] (double). Pairs with no common texel get +inf.
torch::Tensor texel_distances(const torch::Tensor& a, const torch::Tensor& mask_a, const torch::Tensor& b,
                              const torch::Tensor& mask_b);

}  // namespace haar
