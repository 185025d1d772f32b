#pragma once
// The EDM denoiser around the U-Net, D(x; σ, c) = c_skip·x + c_out·F(c_in·x, c_noise, c), and HAAR's
// training loss (haar-python-reference.md §2): with x_σ = x0 + σ·n and target T = (x0 − c_skip·x_σ)/c_out,
//   ℓ_b = w(σ_b) · mean over all C·H·W elements of (m ⊙ (F − T))²,   loss = mean_b ℓ_b,
// where m is the scalp mask (off-scalp texels count as zeros in the mean, as the reference does).
// The scalings and weights are edm.h's, evaluated on the batch of σ.
#include <torch/torch.h>

#include "haar/core/edm.h"
#include "haar/models/unet.h"

namespace haar {

struct DenoiserOptions {
  double sigma_data = 0.5;
  edm::Weighting weighting = edm::Weighting::SoftMinSnr;
  double min_snr_gamma = 5.0;
};

// x [B, C, H, W], sigma [B]; context/context_mask as UNet::forward.
torch::Tensor denoise(UNetImpl& unet, const torch::Tensor& x, const torch::Tensor& sigma, const torch::Tensor& context,
                      const torch::Tensor& context_mask, const DenoiserOptions& o);

// x0 clean latents [B, C, H, W], noise like x0, sigma [B], mask [B, 1, H, W] bool (or undefined = all).
torch::Tensor denoiser_loss(UNetImpl& unet, const torch::Tensor& x0, const torch::Tensor& noise, const torch::Tensor& sigma,
                            const torch::Tensor& context, const torch::Tensor& context_mask, const torch::Tensor& mask,
                            const DenoiserOptions& o);

}  // namespace haar
