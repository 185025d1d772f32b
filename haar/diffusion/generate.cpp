#include "haar/diffusion/generate.h"

#include <ATen/CPUGeneratorImpl.h>
#include <ATen/Parallel.h>

#include <algorithm>
#include <future>

#include "haar/core/error.h"
#include "haar/core/rng.h"
#include "haar/core/runtime.h"
#include "haar/data/synth_shrinkwrap.h"
#include "haar/diffusion/diffusion_model.h"
#include "haar/core/edm.h"
#include "haar/diffusion/upsample.h"
#include "haar/geometry/mesh_query.h"

namespace haar {

namespace {

// Guided D(x; σ) for the rows of `c`, cond and uncond in one batch; counts evaluations into `done`.
DenoiseFn guided_denoiser(HaarDiffusionImpl& net, const TextCondition& c, const GenerateOptions& o, std::int64_t& done, std::int64_t total,
                          const SampleProgressFn& progress) {
  const TextCondition null = null_condition(c.batch(), c.dim(), c.context.device());
  const TextCondition pair = concat_conditions({c, null});
  // D of [x; x] against [cond; uncond], counted as one evaluation of each sample.
  const PairDenoiseFn both = [&net, pair, &done, total, progress, b = c.batch()](const torch::Tensor& x2, double sigma) {
    const torch::Tensor d = net.denoise(x2, torch::full({x2.size(0)}, sigma, x2.options()), pair);
    done += b;
    if (progress) progress(done, total);
    return d;
  };
  DenoiseFn guided = classifier_free_guidance(both, o.cfg_scale);
  if (!net.prior || !o.prior_cfg_scale || *o.prior_cfg_scale == 0) return guided;
  // The conditions are fixed, so the prior's class shift is computed once.
  const torch::Tensor mu = net.prior_mean(pair);
  const torch::Tensor shift = *o.prior_cfg_scale * (mu.narrow(0, 0, c.batch()) - mu.narrow(0, c.batch(), c.batch()));
  return [guided = std::move(guided), shift, sd = net.config().denoiser.sigma_data, cut = o.prior_sigma_min](const torch::Tensor& x,
                                                                                                             double sigma) {
    if (sigma < cut) return guided(x, sigma);
    return guided(x, sigma) + (1.0 - edm::c_skip(sigma, sd)) * shift;
  };
}

}  // namespace

torch::Tensor sample_latents(HaarDiffusionImpl& net, const TextCondition& cond, const std::vector<std::uint64_t>& noise_ids, const GenerateOptions& o,
                             const SampleProgressFn& progress, const torch::Tensor& initial) {
  const std::int64_t n = cond.batch();
  if (static_cast<std::int64_t>(noise_ids.size()) != n)
    throw ShapeError("sample_latents: " + std::to_string(noise_ids.size()) + " noise ids for " + std::to_string(n) + " conditions");
  if (o.steps < 1) throw ConfigError("sampling needs at least 1 step");
  torch::InferenceMode inference;
  const int C = net.config().unet.in_channels, P = net.config().guide_resolution;
  if (initial.defined() && initial.sizes() != torch::IntArrayRef{n, C, P, P})
    throw ShapeError("sample_latents: initial state " + c10::str(initial.sizes()) + " must be [" + std::to_string(n) + ", " +
                     std::to_string(C) + ", " + std::to_string(P) + ", " + std::to_string(P) + "]");
  const torch::Device device = cond.context.device();
  const std::vector<double> sigmas = edm::karras_sigmas(o.steps, o.sigma_min, o.sigma_max, o.rho);
  const std::int64_t total = n * evaluations_per_sample(o.sampler.sampler, o.steps);
  std::int64_t done = 0;

  std::vector<torch::Tensor> out;
  const std::int64_t B = std::max(1, o.batch);
  for (std::int64_t start = 0; start < n; start += B) {
    const std::int64_t stop = std::min(n, start + B);
    // Noise is drawn on the CPU from one generator per sample, so CPU and CUDA runs start alike.
    std::vector<at::Generator> gens;
    for (std::int64_t i = start; i < stop; ++i)
      gens.push_back(at::make_generator<at::CPUGeneratorImpl>(derive_seed(o.seed, "sample", noise_ids[static_cast<std::size_t>(i)])));
    const auto draw = [&] {
      std::vector<torch::Tensor> rows;
      for (auto& g : gens) rows.push_back(torch::randn({C, P, P}, g, torch::kFloat));
      return torch::stack(rows).to(device);
    };
    const torch::Tensor index = torch::arange(start, stop, torch::TensorOptions().dtype(torch::kLong).device(device));
    const DenoiseFn denoise = guided_denoiser(net, select_rows(cond, index), o, done, total, progress);
    // Drawn even when `initial` replaces it, so the ancestral noise that follows is the same either way.
    const torch::Tensor seeded = draw() * sigmas.front();
    const torch::Tensor x = initial.defined() ? initial.slice(0, start, stop).to(device) : seeded;
    out.push_back(sample(denoise, x, sigmas, [&](int) { return draw(); }, o.sampler));
  }
  return torch::cat(out);
}

torch::Tensor invert_latents(HaarDiffusionImpl& net, const torch::Tensor& x0, const TextCondition& cond, const GenerateOptions& o) {
  if (x0.dim() != 4 || x0.size(0) != cond.batch())
    throw ShapeError("invert_latents: latents " + c10::str(x0.sizes()) + " must be [" + std::to_string(cond.batch()) + ", C, P, P]");
  torch::InferenceMode inference;
  std::int64_t done = 0;
  const DenoiseFn denoise = guided_denoiser(net, cond, o, done, 0, {});
  return invert(denoise, x0.to(cond.context.device()), edm::karras_sigmas(o.steps, o.sigma_min, o.sigma_max, o.rho));
}

std::size_t push_out_of_head(Strands& hair, const HeadSdf& sdf, float clearance) {
  // The SDF grid covers the head plus a margin wider than any clearance: outside it no point is near.
  const Eigen::AlignedBox3f region(sdf.origin(), sdf.origin() + (sdf.dims() - Eigen::Vector3i::Ones()).cast<float>() * sdf.voxel());
  // Points move independently, so they are split over the intra-op threads (10 M points of 100k
  // strands take ~0.2 s on one core).
  float* xyz = hair.raw_points().data();
  const std::size_t n = hair.num_points(), parts = static_cast<std::size_t>(std::max(1, at::get_num_threads()));
  std::vector<std::future<std::size_t>> jobs;
  for (std::size_t k = 0; k < parts; ++k) {
    const std::size_t begin = n * k / parts, end = n * (k + 1) / parts;
    jobs.push_back(std::async(worker_launch_policy(), [=, &sdf] { return shrinkwrap(xyz + 3 * begin, end - begin, sdf, clearance, region); }));
  }
  std::size_t moved = 0;
  for (auto& j : jobs) moved += j.get();
  return moved;
}

ScalpMap guide_scalp(const Head& head, int P) { return load_or_build_scalp_map(head.scalp, P, head_fingerprint(head)); }

LatentMap guide_latent_map(const torch::Tensor& normalised, const LatentNormalizer& latents, const ScalpMap& guides) {
  if (normalised.dim() != 3 || normalised.size(1) != guides.T || normalised.size(2) != guides.T)
    throw ShapeError("guide latents must be [C, " + std::to_string(guides.T) + ", " + std::to_string(guides.T) + "], got " +
                     c10::str(normalised.sizes()));
  const torch::Tensor mask = scalp_mask(guides);
  return {latents.denormalise(normalised.to(torch::kCPU, torch::kFloat), mask), mask};
}

DecodedHairstyle decode_hairstyle(DiffusionModel& model, const torch::Tensor& normalised, const ScalpMap& guides, const ScalpMap& target,
                                  const UpsampleOptions& options, std::int64_t max_strands, const HeadSdf* sdf) {
  DecodedHairstyle h;
  h.map = guide_latent_map(normalised, model.config().normalizer, guides);
  h.guides = decode_latent_map(*model.vae(), guides, h.map, model.device());
  h.dense = target.T ? upsample_hairstyle(*model.vae(), h.map, guides, target, options, model.device(), max_strands, 8192, &h.guides)
                     : h.guides;
  if (sdf) {
    push_out_of_head(h.guides, *sdf);
    push_out_of_head(h.dense, *sdf);
  }
  return h;
}

}  // namespace haar
