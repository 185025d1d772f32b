#pragma once
// A linear strand codec: the strand's root-relative points 1…P−1 (3·(P−1) numbers, after the VAE's
// input_scale) projected on their leading principal directions, as Perm's PCA strand basis
// (field-survey.md). Unlike a neural decoder, noise of a given size in a direction decodes to a
// displacement of that size along a data direction, so small latent errors stay small geometric errors.
// Encoder and decoder share one basis, fitted in closed form by `fit_strand_pca` (no SGD).
#include <torch/torch.h>

#include <string>

#include "haar/models/strand_codec.h"

namespace haar {

struct StrandPcaBasis {
  torch::Tensor mean;        // [3·(P−1)]
  torch::Tensor components;  // [latent, 3·(P−1)], orthonormal rows, by decreasing variance
  torch::Tensor variance;    // [latent], the data's variance along each row
  double total_variance = 0;  // over all D directions: variance.sum() / total_variance is the share kept
};

// "" when a pca codec of `points` points can hold `latent` directions (at most 3·(points−1)), else why not.
std::string pca_latent_problem(int latent, int points);

// Principal directions of `points` [N, D] (rows are samples); accumulated in double over row chunks.
// Each direction's largest-magnitude entry is made positive so the basis is deterministic.
StrandPcaBasis fit_pca_basis(const torch::Tensor& points, int latent);

// μ = (x − mean)·Cᵀ, log σ² a constant far below any data variance (the codec is deterministic).
class PcaEncoder : public StrandEncoder {
 public:
  explicit PcaEncoder(const CodecOptions& o);
  torch::Tensor forward(const torch::Tensor& strands) override;
  void set_basis(const StrandPcaBasis& b);

 private:
  torch::Tensor mean_, components_;
};

// Points = mean + z·C, returned as the P−1 segment vectors the VAE sums up again.
class PcaDecoder : public StrandDecoder {
 public:
  explicit PcaDecoder(const CodecOptions& o);
  torch::Tensor forward(const torch::Tensor& z) override;
  void set_basis(const StrandPcaBasis& b);

 private:
  torch::Tensor mean_, components_;
};

}  // namespace haar
