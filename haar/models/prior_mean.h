#pragma once
// A text-conditioned mean map μ(c) [B, C, P, P] of the normalised latent maps, the diffusion's data mean
// (denoiser.h): the layout an attribute word sets (a fringe at the hairline, the length of every strand)
// is a shift of the conditional mean, which an MSE-trained denoiser learns only in proportion to its
// share of the denoising error (0.5 % for bangs at σ = 80, docs/eval/report.md). μ(c) is regressed on
// the clean maps with its own loss instead, where every sample of every σ informs it.
//   μ(c) = mean + Σ_k a_k(c)·basis_k,   a = MLP(masked mean of the text tokens)   (rank K)
// `basis` starts at zero, so μ starts at `mean` (set_mean: the data's per-texel mean).
// μ never enters D or its loss: sampling adds (1 − c_skip)·s_prior·(μ_c − μ_u) to the guided D
// (generate.h), which under a Gaussian view of the data is the part of the posterior mean that a
// denoiser blind to the condition misses.
#include <torch/torch.h>

namespace haar {

class ConfigReader;

struct PriorMeanOptions {
  int rank = 0;     // K basis maps; 0 = no prior mean (the reference)
  int width = 256;  // hidden width of the coefficient MLP
  double loss_weight = 1.0;
  // `own`: the prior reads its own text transformer (HaarDiffusion::prior_text), trained with it, so its
  // features may serve the prior's loss without moving the ones the U-Net reads.
  bool own_text = false;
};

// Reads (and finishes) a `prior:` section.
PriorMeanOptions read_prior_mean_options(ConfigReader section);

class PriorMeanImpl : public torch::nn::Module {
 public:
  PriorMeanImpl(const PriorMeanOptions& o, std::int64_t context_dim, std::int64_t channels, std::int64_t resolution);
  // context [B, L, D], mask [B, L] bool → [B, C, P, P].
  torch::Tensor forward(const torch::Tensor& context, const torch::Tensor& mask);
  void set_mean(const torch::Tensor& mean);  // [C, P, P]

  torch::nn::Sequential mlp{nullptr};
  torch::Tensor basis;  // [K, C, P, P]
  torch::Tensor mean;   // [C, P, P]
};
TORCH_MODULE(PriorMean);

// Masked mean over C·P·P of (x0 − μ)², as the denoising loss averages (off-scalp texels count as zeros),
// averaged over the batch. mask [B, 1, P, P] bool, or undefined = all.
torch::Tensor prior_mean_loss(const torch::Tensor& x0, const torch::Tensor& mu, const torch::Tensor& mask);

}  // namespace haar
