#include "haar/diffusion/denoiser.h"

#include "haar/diffusion/scalings.h"

namespace haar {

EdmScalings edm_scalings(const torch::Tensor& sigma, double sd) {
  const torch::Tensor s2 = sigma.pow(2), d2 = torch::full_like(sigma, sd * sd);
  return {d2 / (s2 + d2), sigma * sd / (s2 + d2).sqrt(), 1.0 / (s2 + d2).sqrt()};
}

namespace {

// Per-sample scalings as [B, 1, 1, 1] tensors, so one formula serves a batch of different σ.
EdmScalings scalings(const torch::Tensor& sigma, double sd) {
  const EdmScalings k = edm_scalings(sigma, sd);
  return {k.skip.view({-1, 1, 1, 1}), k.out.view({-1, 1, 1, 1}), k.in.view({-1, 1, 1, 1})};
}

// edm::loss_weight for a batch of σ, on σ's device (no host round trip per step).
torch::Tensor loss_weights(const torch::Tensor& sigma, const DenoiserOptions& o) {
  const double d2 = o.sigma_data * o.sigma_data;
  const torch::Tensor s2 = sigma.to(torch::kDouble).pow(2);
  const torch::Tensor cout2 = s2 * d2 / (s2 + d2), snr = d2 / s2;
  switch (o.weighting) {
    case edm::Weighting::SoftMinSnr: return cout2 * snr / (1 + snr) / d2;
    case edm::Weighting::MinSnr: return cout2 * snr.clamp_max(o.min_snr_gamma) / d2;
    case edm::Weighting::Snr: return cout2 * snr / d2;
    case edm::Weighting::Uniform: return torch::ones_like(s2);
  }
  return torch::ones_like(s2);
}

}  // namespace

torch::Tensor denoise(UNetImpl& unet, const torch::Tensor& x, const torch::Tensor& sigma, const torch::Tensor& context,
                      const torch::Tensor& context_mask, const DenoiserOptions& o, const torch::Tensor& mean) {
  const EdmScalings k = scalings(sigma, o.sigma_data);
  const torch::Tensor f = k.out * unet.forward(k.in * x, sigma, context, context_mask);
  if (!mean.defined()) return k.skip * x + f;
  return mean + k.skip * (x - mean) + f;
}

torch::Tensor denoiser_loss(UNetImpl& unet, const torch::Tensor& x0, const torch::Tensor& noise, const torch::Tensor& sigma,
                            const torch::Tensor& context, const torch::Tensor& context_mask, const torch::Tensor& mask, const DenoiserOptions& o,
                            const torch::Tensor& mean) {
  const EdmScalings k = scalings(sigma, o.sigma_data);
  const torch::Tensor noised = x0 + sigma.view({-1, 1, 1, 1}) * noise;
  torch::Tensor target = x0 - k.skip * noised;
  if (mean.defined()) target = target - (1 - k.skip) * mean.detach();  // x0 − μ − c_skip·(x_σ − μ)
  target = target / k.out;
  torch::Tensor diff = unet.forward(k.in * noised, sigma, context, context_mask) - target;
  if (o.metric.defined()) diff = torch::einsum("bchw,cd->bdhw", {diff, o.metric.to(diff.device(), diff.scalar_type())});
  if (mask.defined()) diff = diff * mask.to(diff.dtype());
  return (loss_weights(sigma.detach(), o).to(diff.dtype()) * diff.pow(2).flatten(1).mean(1)).mean();
}

}  // namespace haar
