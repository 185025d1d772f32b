#include "haar/diffusion/texture_guidance.h"

#include <array>
#include <cmath>

#include "haar/core/error.h"
#include "haar/data/attributes.h"
#include "haar/models/attribute_classifier.h"

namespace haar {
namespace {

// Median curvature of the held-out reference hairstyles per texture (docs/eval/report.md, "Why texture
// does not follow"), in Texture order.
constexpr std::array<double, 4> kTextureCurvature = {8.0, 28.0, 79.0, 106.0};

}  // namespace

torch::Tensor strand_curvature(const torch::Tensor& pts, int skip) {
  if (pts.dim() != 3 || pts.size(2) != 3 || pts.size(1) < skip + 3)
    throw ShapeError("strand_curvature: points " + c10::str(pts.sizes()) + " must be [M, P, 3] with P ≥ " + std::to_string(skip + 3));
  const torch::Tensor seg = pts.slice(1, skip).diff(1, 1);
  const torch::Tensor a = seg.slice(1, 0, -1), b = seg.slice(1, 1);
  // atan2(|a×b|, a·b): the turning angle, differentiable also where strands are straight (+tiny).
  const torch::Tensor turn = torch::atan2(torch::linalg_cross(a, b, -1).norm(2, -1) + 1e-12, (a * b).sum(-1)).sum(1);
  return turn / seg.norm(2, -1).sum(1).clamp_min(1e-9);
}

torch::Tensor texture_targets(const torch::Tensor& allowed) {
  const AttributeHead& head = attribute_heads()[1];
  if (allowed.dim() != 2 || allowed.size(1) != attribute_logits())
    throw ShapeError("texture_targets: allowed " + c10::str(allowed.sizes()) + " must be [N, " + std::to_string(attribute_logits()) + "]");
  const torch::Tensor t = allowed.narrow(1, head.offset, head.classes).to(torch::kCPU, torch::kFloat);
  const torch::Tensor log_k = torch::tensor(std::vector<double>(kTextureCurvature.begin(), kTextureCurvature.end())).log().to(torch::kFloat);
  const torch::Tensor n = t.sum(1);
  const torch::Tensor k = ((t * log_k).sum(1) / n.clamp_min(1)).exp();
  return torch::where(n < static_cast<double>(head.classes), k, torch::zeros_like(k));
}

DenoiseFn texture_guided(DenoiseFn denoise, const TextureGuidance& g, const torch::Tensor& targets) {
  if (!g.active()) return denoise;
  if (!g.vae || !g.mask.defined()) throw ShapeError("texture guidance: no decoder or guide mask given");
  if (!targets.gt(0).any().item<bool>()) return denoise;  // no row states a texture
  // Built once, as normal tensors: the sampler runs under InferenceMode, and what the graph saves for
  // backward must not be an inference tensor.
  c10::InferenceMode normal(false);
  const torch::Device device = g.vae->parameters().front().device();  // where the sampler's latents live
  const torch::Tensor mask = g.mask.to(device).clone(), texels = mask.flatten().nonzero().squeeze(1);
  LatentNormalizer latents = g.latents;
  latents.mean = latents.mean.to(device).clone(), latents.forward = latents.forward.to(device).clone();
  latents.inverse = latents.inverse.to(device).clone();
  const torch::Tensor target = targets.to(device, torch::kFloat).clone();
  const torch::Tensor log_target = target.clamp_min(1e-6).log().unsqueeze(1), on = target.gt(0).to(torch::kFloat);
  return [denoise = std::move(denoise), g, mask, texels, latents, log_target, on](const torch::Tensor& x, double sigma) {
    torch::Tensor d = denoise(x, sigma);
    if (on.size(0) != x.size(0))
      throw ShapeError("texture guidance: " + std::to_string(on.size(0)) + " targets for a batch of " + std::to_string(x.size(0)));
    if (sigma > g.sigma_max) return d;
    c10::InferenceMode normal_mode(false);
    torch::AutoGradMode grad(true);
    const torch::Tensor z = d.detach().to(torch::kFloat).clone().requires_grad_(true);
    const torch::Tensor raw = latents.denormalise(z, mask);
    const std::int64_t B = z.size(0), C = raw.size(1);
    const torch::Tensor lat = raw.flatten(2).index_select(2, texels).permute({0, 2, 1}).reshape({-1, C});
    const torch::Tensor pts = g.vae.ptr()->decode(lat);
    const torch::Tensor log_k = strand_curvature(pts).clamp_min(1.0).log().view({B, -1});
    const torch::Tensor log_len = pts.diff(1, 1).norm(2, -1).sum(1).clamp_min(1e-9).log();
    const torch::Tensor err = ((log_k - log_target).pow(2).mean(1) * on).sum();
    torch::Tensor step = torch::autograd::grad({err}, {z}, {}, /*retain_graph=*/true)[0];
    // Each texel's latent decodes only its own strand, so the projection is per texel.
    const torch::Tensor h = torch::autograd::grad({log_len.sum()}, {z})[0];
    step = step - h * (step * h).sum(1, true) / ((h * h).sum(1, true) + 1e-20);
    return (d - step.to(d.dtype()) * g.scale).detach();
  };
}

}  // namespace haar
