#pragma once
// Text → hairstyle with a trained model: seeded initial noise, the σ schedule, the sampler with batched
// classifier-free guidance, and decoding of the guide latents into world-space strands on the head.
// Shared by haar_sample, the training previews, haar_edit and haar_eval.
#include <torch/torch.h>

#include <cstdint>
#include <functional>
#include <optional>
#include <vector>

#include "haar/diffusion/sampling.h"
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
  // Guidance of the prior mean (model.prior), which is not in D: where σ >= prior_sigma_min, sampling adds
  // (1 − c_skip)·prior_cfg_scale·(μ_c − μ_u) to the CFG-guided D. Below that σ the U-Net has formed the
  // strands, and a class mean added on top of them counts the class twice. Unset (or no prior): none.
  std::optional<double> prior_cfg_scale;
  double prior_sigma_min = 0.0;
  std::uint64_t seed = 0;
  int batch = 8;  // samples denoised together (each is two rows with CFG)
};

// Sample i of a run draws all its noise (initial and ancestral) from stream (seed, "sample", noise_id[i]):
// the result does not depend on batch size or on the other samples, and rows with equal noise ids share
// noise (interpolation). Returns normalised latents [N, C, P, P].
using SampleProgressFn = std::function<void(std::int64_t done_evaluations, std::int64_t total_evaluations)>;
// `initial` [N, C, P, P], when given, replaces the seeded start (it is the state at σ_max, e.g. from
// invert_latents); ancestral noise still comes from the seeded streams.
torch::Tensor sample_latents(HaarDiffusionImpl& net, const TextCondition& cond, const std::vector<std::uint64_t>& noise_ids,
                             const GenerateOptions& options, const SampleProgressFn& progress = {}, const torch::Tensor& initial = {});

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
