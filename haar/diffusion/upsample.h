#pragma once
// Dense hairstyles from a guide latent map (haar-python-reference §6): the diffusion model's [C, P, P]
// guide map is upsampled onto a target scalp raster of resolution R and every on-scalp target texel is
// decoded into a strand. Three modes, as in HAAR:
//   Nearest   the guide cell under the texel (PyTorch legacy nearest, cell = floor(dst·P/R));
//   Bilinear  bilinear interpolation (align_corners = false: guide coordinate (dst + 0.5)·P/R − 0.5);
//   Mixed     w·nearest + (1 − w)·bilinear with w = blend_weight(similarity), similar neighbours →
//             bilinear, dissimilar ones (partings, borders) → nearest; then a per-texel noise.
// What this does better than the reference (§6.4, §10):
//   * Only valid guide cells are used. Bilinear interpolates latents·mask and mask and divides, so the
//     unsupervised latents of off-scalp cells never bleed in; Nearest never picks an off-scalp cell.
//     A texel with no valid cell around it takes the nearest valid guide cell (Euclidean distance in
//     guide coordinates, ties to the lowest row-major index).
//   * The similarity is averaged over the valid neighbours only (an off-scalp neighbour does not count
//     as similarity 0), and it is interpolated with the same mask-normalised bilinear as the latents.
//   * The blend weight is clamped to [0, 1] (the reference extrapolates to f(−1) = 2.63).
//   * All randomness (noise magnitudes, signs, the strand subset) comes from `seed`.
#include <torch/torch.h>

#include <cstdint>
#include <string>

#include "haar/geometry/strands.h"
#include "haar/models/latent_map.h"

namespace haar {

struct ScalpMap;
struct TriMesh;

enum class UpsampleMode { Nearest, Bilinear, Mixed };

// "nearest" | "bilinear" | "mixed"; anything else throws ConfigError listing the choices.
UpsampleMode upsample_mode_from_string(const std::string& name);
std::string to_string(UpsampleMode mode);

struct UpsampleOptions {
  UpsampleMode mode = UpsampleMode::Mixed;
  bool noise = true;  // Mixed only (as in the reference, Nearest and Bilinear add no noise)
  double noise_mean = 0.15, noise_std = 0.05;
  std::uint64_t seed = 0;
};

// HAAR's blend weight f(s) = 1 − 1.63·s⁵ for s ≤ 0.9, else 0.4 − 0.4·s, clamped to [0, 1]. The clamp
// matters for s < 0 (anti-parallel neighbours, e.g. across a parting), where the polynomial exceeds 1
// (f(−1) = 2.63): w·nearest + (1 − w)·bilinear would then extrapolate past the nearest latent, away from
// anything the VAE was trained on, instead of staying a convex blend. It also keeps f(s > 1) = 0.
double blend_weight(double s);
torch::Tensor blend_weight(const torch::Tensor& s);  // elementwise, same dtype and device

// Strand similarity of guide strands (§6.4 step 3). segments: [H, W, S, 3] world-space segment vectors
// p[k+1] − p[k] of the strand decoded at each cell (any values where invalid); valid: [H, W] bool.
// Per axis a cell is compared with its + neighbour (+u = column + 1, +v = row + 1), or with its −
// neighbour where the + one is missing (array edge, as in the reference, or invalid); the similarity
// of a pair is the mean over the S segments of cos(Δ₁, Δ₂) = Δ₁·Δ₂ / (|Δ₁||Δ₂| + 1e-20). s is the mean
// over the axes that found a valid neighbour: 0 where none did and at invalid cells. Returns [H, W]
// float32 on the segments' device.
torch::Tensor strand_similarity(const torch::Tensor& segments, const torch::Tensor& valid);

// Segment vectors [P, P, S, 3] of strands decoded from the cells of `mask` ([P, P] bool), given in
// row-major order of the mask's true cells (what decode_latent_map returns); zeros elsewhere.
torch::Tensor guide_segments(const Strands& decoded, const torch::Tensor& mask);

// Upsamples guide.latents [C, P, P] (valid cells guide.mask [P, P]) onto `target` (resolution R).
// similarity [P, P] is needed in Mixed mode only (it may be undefined otherwise). The result is
// [C, R, R] float32 on the guide's device, zero off the target scalp, with mask = the target's valid
// texels. The noise is drawn on the CPU from `seed` (then moved), so a seed gives the same draws on
// every device; the per-texel draws are made for all valid texels in row-major order. Throws
// ShapeError on mismatched shapes or a guide without valid cells.
LatentMap upsample_latent_map(const LatentMap& guide, const torch::Tensor& similarity, const ScalpMap& target,
                              const UpsampleOptions& options);

// The whole §6 pipeline: in Mixed mode decodes the guides on guide_scalp (resolution P; cells of
// guide.mask that are off guide_scalp get similarity 0), computes their similarity, upsamples onto
// `target` and decodes the dense map with decode_latent_map in chunks of `batch`. max_strands = 0
// decodes every valid target texel (row-major order); otherwise a seeded random subset of that many
// texels (kept in row-major order; the noise at a texel does not depend on the subset). The VAE must
// live on `device`. Callers that have already decoded the guides (decode_latent_map of `guide` on
// guide_scalp, one strand per decodable cell) pass them as `decoded_guides` to skip the second decode.
Strands upsample_hairstyle(StrandVAEImpl& vae, const LatentMap& guide, const ScalpMap& guide_scalp,
                           const ScalpMap& target, const UpsampleOptions& options, torch::Device device = torch::kCPU,
                           std::int64_t max_strands = 0, std::int64_t batch = 8192,
                           const Strands* decoded_guides = nullptr);

// The smallest resolution R (2 ≤ R ≤ 1024) whose raster of `scalp` has at least n valid texels, found
// from the coverage fraction of a 128² raster and then verified (and adjusted by ±1) by rasterising at
// the estimate, so it typically costs two or three rasterisations. The count is nearly but not exactly
// monotone in R, so "smallest" holds locally around the estimate. Throws ConfigError when n < 1 or
// when even R = 1024 has fewer than n texels.
int resolution_for_strands(const TriMesh& scalp, std::int64_t n);

}  // namespace haar
