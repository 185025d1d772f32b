#pragma once
// Latent hair maps: the strand VAE applied to every in-scalp texel of a hair map. Encoding turns a
// hairstyle into the [C, T, T] map the diffusion model works on; decoding turns a map back into
// world-space strands rooted on the head. Both run batched under InferenceMode.
#include <torch/torch.h>

#include "haar/geometry/strands.h"
#include "haar/models/strand_vae.h"

namespace haar {

struct ScalpMap;

struct LatentMap {
  torch::Tensor latents;  // [C, T, T] float32, zero off the scalp
  torch::Tensor mask;     // [T, T] bool, true on the scalp
  int T() const { return static_cast<int>(mask.size(0)); }
};

// [T, T] bool, true on the scalp's valid texels.
torch::Tensor scalp_mask(const ScalpMap& scalp);

// μ of the strand at each valid texel of `strands`' hair map on `scalp`.
LatentMap encode_hair_map(StrandVAEImpl& vae, const ScalpMap& scalp, const Strands& strands,
                          torch::Device device = torch::kCPU, std::int64_t batch = 8192);

// Decodes every masked texel into a world-space strand rooted at its texel. Throws ShapeError when the
// map does not match the scalp raster or the VAE's latent size.
Strands decode_latent_map(StrandVAEImpl& vae, const ScalpMap& scalp, const LatentMap& map,
                          torch::Device device = torch::kCPU, std::int64_t batch = 8192);

}  // namespace haar
