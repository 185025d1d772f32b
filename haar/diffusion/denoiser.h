#pragma once
// The EDM denoiser around the U-Net, D(x; σ, c) = c_skip·x + c_out·F(c_in·x, c_noise, c), and HAAR's
// training loss (haar-python-reference.md §2): with x_σ = x0 + σ·n and target T = (x0 − c_skip·x_σ)/c_out,
//   ℓ_b = w(σ_b) · mean over all C·H·W elements of (m ⊙ (F − T)·M)²,   loss = mean_b ℓ_b,
// where m is the scalp mask (off-scalp texels count as zeros in the mean, as the reference does) and M
// the options' metric (the identity unless one is set).
// With a data mean μ (a prior mean, prior_mean.h; undefined = 0, the reference), the preconditioning is
// EDM's for data centred on μ: D = μ + c_skip·(x − μ) + c_out·F(c_in·x, …), T = (x0 − μ − c_skip·(x_σ − μ))/c_out.
// D is then exact for x0 ~ N(μ, σ_data²) with F = 0, and unchanged at small σ, where c_skip → 1. The
// network still reads x itself, so a model warm-started without μ sees the inputs it was trained on.
#include <torch/torch.h>

#include "haar/diffusion/edm.h"
#include "haar/models/unet.h"

namespace haar {

struct DenoiserOptions {
  double sigma_data = 0.5;
  edm::Weighting weighting = edm::Weighting::SoftMinSnr;
  double min_snr_gamma = 5.0;
  // A per-texel linear map M [C, C] of F − T before squaring, (F − T)·M (undefined = none): the loss
  // measured in another metric than the one the network works in (DiffusionModelConfig::loss_metric).
  torch::Tensor metric;
};

// x [B, C, H, W], sigma [B]; context/context_mask as UNet::forward.
torch::Tensor denoise(UNetImpl& unet, const torch::Tensor& x, const torch::Tensor& sigma, const torch::Tensor& context,
                      const torch::Tensor& context_mask, const DenoiserOptions& o, const torch::Tensor& mean = {});

// x0 clean latents [B, C, H, W], noise like x0, sigma [B], mask [B, 1, H, W] bool (or undefined = all);
// mean like x0 or undefined, held constant (no gradient flows into it from this loss).
torch::Tensor denoiser_loss(UNetImpl& unet, const torch::Tensor& x0, const torch::Tensor& noise, const torch::Tensor& sigma,
                            const torch::Tensor& context, const torch::Tensor& context_mask, const torch::Tensor& mask, const DenoiserOptions& o,
                            const torch::Tensor& mean = {});

}  // namespace haar
