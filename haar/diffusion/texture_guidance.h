#pragma once
// Texture guidance on decoded geometry: at each step the denoised prediction D(x; σ) is decoded by the
// strand VAE, and D moves down the gradient of how far its strands' curvature is from the stated
// texture's, D ← D − s·∇_D mean_strands (ln κ − ln κ*)², while each texel's step is projected off the
// direction that changes its strand's arc length, so the edit bends strands without growing or cutting
// them. κ is total turning per arc length past the root zone (what the texture measurement is built
// on, haar/eval/attributes.h); κ* is the median of held-out hairstyles of the stated class.
//
// Why on the geometry: the EDM loss gives the texture word almost no signal, and a classifier on noisy
// maps is satisfied by latents whose strands do not curl (docs/eval/report.md). The decoder is what
// turns latents into curls, so it is the one to ask.
#include <torch/torch.h>

#include "haar/diffusion/latent_normalizer.h"
#include "haar/diffusion/sampling.h"
#include "haar/models/strand_vae.h"

namespace haar {

struct TextureGuidance {
  double scale = 0.0;      // s; 0 = off
  double sigma_max = 5.0;  // guide only at σ ≤ this (above it D is a blur of many hairstyles)
  StrandVAE vae{nullptr};  // the model's decoder, its latent normalisation and guide mask
  LatentNormalizer latents;
  torch::Tensor mask;  // [P, P] bool
  bool active() const { return scale > 0.0; }
};

// Total turning / arc length (1/m) of each strand's points from index `skip` on: pts [M, P, 3] → [M].
torch::Tensor strand_curvature(const torch::Tensor& pts, int skip = 10);

// κ* per row from classes allowed per row (attribute_guidance.h's allowed_classes): the geometric mean of
// the allowed textures' medians, or 0 where the prompt states no texture. [N] float.
torch::Tensor texture_targets(const torch::Tensor& allowed);

// `denoise` with texture guidance for rows with targets [B] (0 = unguided).
DenoiseFn texture_guided(DenoiseFn denoise, const TextureGuidance& guidance, const torch::Tensor& targets);

}  // namespace haar
