#include "haar/diffusion/denoiser.h"

namespace haar {
namespace {

// σ [B] as [B, 1, 1, 1], so one scaling per sample broadcasts over its map.
torch::Tensor per_sample(const torch::Tensor& sigma) { return sigma.view({-1, 1, 1, 1}); }

// F(c_in·x, c_noise(σ), c): the network is told σ in the form its weights were trained with.
torch::Tensor network(UNetImpl& unet, const torch::Tensor& scaled_x, const torch::Tensor& sigma, const torch::Tensor& context,
                      const torch::Tensor& context_mask) {
  const auto mode = unet.options().quarter_log_sigma ? edm::NoiseEmbedding::QuarterLogSigma : edm::NoiseEmbedding::RawSigma;
  return unet.forward(scaled_x, edm::c_noise(sigma, mode), context, context_mask);
}

}  // namespace

torch::Tensor denoise(UNetImpl& unet, const torch::Tensor& x, const torch::Tensor& sigma, const torch::Tensor& context,
                      const torch::Tensor& context_mask, const DenoiserOptions& o) {
  const torch::Tensor s = per_sample(sigma);
  return edm::c_skip(s, o.sigma_data) * x + edm::c_out(s, o.sigma_data) * network(unet, edm::c_in(s, o.sigma_data) * x, sigma, context, context_mask);
}

torch::Tensor denoiser_loss(UNetImpl& unet, const torch::Tensor& x0, const torch::Tensor& noise, const torch::Tensor& sigma,
                            const torch::Tensor& context, const torch::Tensor& context_mask, const torch::Tensor& mask,
                            const DenoiserOptions& o) {
  const torch::Tensor s = per_sample(sigma);
  const torch::Tensor noised = x0 + s * noise;
  const torch::Tensor target = (x0 - edm::c_skip(s, o.sigma_data) * noised) / edm::c_out(s, o.sigma_data);
  torch::Tensor diff = network(unet, edm::c_in(s, o.sigma_data) * noised, sigma, context, context_mask) - target;
  if (mask.defined()) diff = diff * mask.to(diff.dtype());
  // The weights in double, on σ's device: no host round trip per step.
  const torch::Tensor w = edm::loss_weight(sigma.detach().to(torch::kDouble), o.sigma_data, o.weighting, o.min_snr_gamma);
  return (w.to(diff.dtype()) * diff.pow(2).flatten(1).mean(1)).mean();
}

}  // namespace haar
