#pragma once
// Text → hairstyle with a trained model: seeded initial noise, the σ schedule, the sampler with batched
// classifier-free guidance, and decoding of the guide latents into world-space strands on the head.
// Shared by haar_sample, the training previews, haar_edit and haar_eval.
#include <torch/torch.h>

#include <cstdint>
#include <functional>
#include <optional>
#include <vector>

#include "haar/diffusion/attribute_guidance.h"
#include "haar/diffusion/sampling.h"
#include "haar/diffusion/texture_guidance.h"
#include "haar/geometry/head.h"
#include "haar/geometry/scalp.h"
#include "haar/models/latent_map.h"
#include "haar/text/text_condition.h"

namespace haar {

class DiffusionModel;
class HaarDiffusionImpl;

struct GenerateOptions {
  int steps = 50;  // σ levels of the Karras schedule (network evaluations per sample for Euler methods)
  double sigma_min = 0.01, sigma_max = 80.0, rho = 7.0;
  SamplerOptions sampler;
  double cfg_scale = 1.5;
  // Guidance on the prior mean's share of D, (1 − c_skip)·μ (model.prior): the total weight s_prior of its
  // class shift μ_c − μ_u. A centred prior gets s from plain CFG, so where s_prior differs, D_guided +
  // (1 − c_skip)·(s_prior − s)·(μ_c − μ_u); μ_c is already the data's conditional mean, so 1 keeps it as it
  // is while the U-Net's part is guided at cfg_scale. A guidance-mode prior is not in D, so the term is
  // (1 − c_skip)·s_prior·(μ_c − μ_u). Unset (or no prior): plain CFG, which a guidance-mode prior leaves out.
  std::optional<double> prior_cfg_scale;
  // The prior term acts only where σ >= this: below it the U-Net has formed the strands, and a class mean
  // added on top of them double-counts it (a pixie prompt grows strands standing off the head).
  double prior_sigma_min = 0.0;
  // Where the prior term acts, it replaces the U-Net's guidance instead of adding to it: D_u + (1 − c_skip)·
  // s_prior·(μ_c − μ_u), so a class the U-Net already follows (length) is not counted twice, and one
  // network evaluation per step suffices there.
  bool prior_replaces_cfg = false;
  std::uint64_t seed = 0;
  int batch = 8;  // samples denoised together (each is two rows with CFG)
  AttributeGuidance guidance;  // classifier guidance on top of CFG (attribute_guidance.h); off by default
  TextureGuidance texture;     // guidance on the decoded strands' curvature (texture_guidance.h); off by default
};

// Sample i of a run draws all its noise (initial and ancestral) from stream (seed, "sample", noise_id[i]):
// the result does not depend on batch size or on the other samples, and rows with equal noise ids share
// noise (interpolation). Returns normalised latents [N, C, P, P].
using SampleProgressFn = std::function<void(std::int64_t done_evaluations, std::int64_t total_evaluations)>;
// `initial` [N, C, P, P], when given, replaces the seeded start (it is the state at σ_max, e.g. from
// invert_latents); ancestral noise still comes from the seeded streams. `allowed` [N, K] (allowed_classes)
// is what options.guidance and options.texture steer each row toward; required when either is active.
torch::Tensor sample_latents(HaarDiffusionImpl& net, const TextCondition& cond, const std::vector<std::uint64_t>& noise_ids,
                             const GenerateOptions& options, const SampleProgressFn& progress = {}, const torch::Tensor& initial = {},
                             const torch::Tensor& allowed = {});

// The σ_max state from which options' schedule, condition and guidance lead back to the normalised
// latents x0 [N, C, P, P] (invert() on the guided denoiser). Deterministic samplers only use it well.
torch::Tensor invert_latents(HaarDiffusionImpl& net, const torch::Tensor& x0, const TextCondition& cond, const GenerateOptions& options);

// The guide grid of a model: the P×P scalp raster, whose valid texels hold the guide strands.
ScalpMap guide_scalp(const Head& head, int P);

// Latents [C, P, P] of the model's normalised space → a LatentMap of raw VAE latents on the guide grid.
struct LatentNormalizer;
LatentMap guide_latent_map(const torch::Tensor& normalised, const LatentNormalizer& latents, const ScalpMap& guides);

// A sample made whole: its raw guide map, the decoded guide strands and the dense hairstyle upsampled
// onto `target` (the guides themselves when target.T == 0; max_strands as in upsample_hairstyle). With
// an SDF, both strand sets are pushed out of the head (push_out_of_head).
class HeadSdf;
struct UpsampleOptions;
struct DecodedHairstyle {
  LatentMap map;
  Strands guides, dense;
};
DecodedHairstyle decode_hairstyle(DiffusionModel& model, const torch::Tensor& normalised, const ScalpMap& guides, const ScalpMap& target,
                                  const UpsampleOptions& options, std::int64_t max_strands, const HeadSdf* sdf);

// Pushes points that decoding left inside (or nearer than `clearance` to) the head out along the SDF
// gradient, as the synthesiser's last operator does for its own data. Returns how many points moved.
std::size_t push_out_of_head(Strands& hair, const HeadSdf& sdf, float clearance = 8e-4f);

}  // namespace haar
