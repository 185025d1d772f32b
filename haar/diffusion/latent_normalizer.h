#pragma once
// The map between the strand VAE's raw latents and the space the diffusion model works in, applied per
// texel over channels: z = (x − μ)·A, x = z·A⁻¹ + μ, zero off the scalp.
//
// Why whitening: the VAE's latents are far from isotropic (on the synthetic dataset the top 3 of 64
// principal directions hold 61 % of the variance and the last one 3e-5 of the first), while the decoder
// is about as sensitive to the small directions as to the large ones. With one global scale the denoiser
// learns the small directions last, and under-trained samples carry 30–600× the data's variance there,
// which decodes into kinks (bench/diag_latent_space). Whitening (ZCA: A = E·diag(σ_d/√λ)·Eᵀ) gives every
// direction the variance σ_d², so the loss weighs them by their spread, not their raw size.
#include <torch/torch.h>

#include <filesystem>
#include <string>

namespace haar {

enum class LatentNormalization { Scale, Whiten };

struct LatentNormalizer {
  torch::Tensor mean;     // [C]   μ
  torch::Tensor forward;  // [C, C] A
  torch::Tensor inverse;  // [C, C] A⁻¹

  // x·scale (the reference's global latent scale).
  static LatentNormalizer scale(std::int64_t channels, double scale);
  // ZCA whitening to standard deviation sigma_data from samples [M, C] of in-scalp latents; eigenvalues
  // below floor·λ_max are raised to it, so near-null directions are not amplified without bound.
  static LatentNormalizer whiten(const torch::Tensor& samples, double sigma_data, double floor);

  std::int64_t channels() const { return mean.size(0); }
  // raw [..., C, P, P] → normalised, and back; `mask` ([P, P] or broadcastable to [..., 1, P, P]) zeroes
  // off-scalp texels. The result is float32 on the input's device.
  torch::Tensor normalise(const torch::Tensor& raw, const torch::Tensor& mask) const;
  torch::Tensor denormalise(const torch::Tensor& normalised, const torch::Tensor& mask) const;

  // latents.safetensors in a model directory (mean, forward, inverse).
  void save(const std::filesystem::path& path) const;
  static LatentNormalizer load(const std::filesystem::path& path, std::int64_t channels);
};

}  // namespace haar
