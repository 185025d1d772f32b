#include "haar/diffusion/latent_normalizer.h"

#include <cstdio>

#include "haar/core/cache_file.h"
#include "haar/core/error.h"
#include "haar/core/safetensors.h"
#include "haar/core/shape_string.h"

namespace haar {
namespace {

// x [..., C, P, P] times M [C, C] over the channel axis, masked.
torch::Tensor apply_channels(const torch::Tensor& x, const torch::Tensor& shift, const torch::Tensor& m, bool shift_first,
                             const torch::Tensor& mask) {
  const std::int64_t C = m.size(0);
  if (x.dim() < 3 || x.size(-3) != C)
    throw ShapeError("latent normaliser: expected latents [..., " + std::to_string(C) + ", P, P], got " + shape_string(x));
  const auto dev = x.device();
  torch::Tensor t = x.to(torch::kFloat).movedim(-3, -1);
  const torch::Tensor s = shift.to(dev), mm = m.to(dev);
  t = shift_first ? torch::matmul(t - s, mm) : torch::matmul(t, mm) + s;
  t = t.movedim(-1, -3);
  if (!mask.defined()) return t;
  const torch::Tensor k = mask.dim() == 2 ? mask.unsqueeze(0) : mask;
  return t * k.to(dev, torch::kFloat);
}

}  // namespace

LatentNormalizer LatentNormalizer::scale(std::int64_t channels, double scale) {
  if (channels <= 0 || !(scale > 0)) throw ShapeError("latent normaliser: need channels > 0 and a positive scale");
  return {torch::zeros({channels}), torch::eye(channels) * scale, torch::eye(channels) / scale};
}

LatentNormalizer LatentNormalizer::whiten(const torch::Tensor& samples, double sigma_data, double floor) {
  if (samples.dim() != 2 || samples.size(0) < 2 * samples.size(1))
    throw ShapeError("latent whitening: need samples [M, C] with M ≥ 2C, got " + shape_string(samples));
  const torch::Tensor x = samples.to(torch::kDouble);
  const torch::Tensor mu = x.mean(0);
  const torch::Tensor centred = x - mu;
  const torch::Tensor cov = centred.t().mm(centred) / static_cast<double>(x.size(0) - 1);
  const auto [lambda, E] = torch::linalg_eigh(cov);
  const torch::Tensor l = lambda.clamp_min(floor * lambda.max().item<double>()).clamp_min(1e-20);
  const torch::Tensor a = E.mm(torch::diag(sigma_data / l.sqrt())).mm(E.t());
  const torch::Tensor ai = E.mm(torch::diag(l.sqrt() / sigma_data)).mm(E.t());
  return {mu.to(torch::kFloat), a.to(torch::kFloat), ai.to(torch::kFloat)};
}

torch::Tensor LatentNormalizer::normalise(const torch::Tensor& raw, const torch::Tensor& mask) const {
  return apply_channels(raw, mean, forward, true, mask);
}

torch::Tensor LatentNormalizer::denormalise(const torch::Tensor& normalised, const torch::Tensor& mask) const {
  return apply_channels(normalised, mean, inverse, false, mask);
}

void LatentNormalizer::save(const std::filesystem::path& path) const {
  write_safetensors(path, {{"mean", mean}, {"forward", forward}, {"inverse", inverse}}, {{"haar.kind", "latent_normalizer"}});
}

LatentNormalizer LatentNormalizer::load(const std::filesystem::path& path, std::int64_t channels) {
  const TensorMap t = read_safetensors(path);
  const auto get = [&](const std::string& name, torch::IntArrayRef shape) {
    const auto it = t.find(name);
    if (it == t.end() || it->second.sizes() != shape)
      throw IoError(path.string() + ": expected tensor '" + name + "' of shape " + c10::str(shape) +
                    " (a latent normaliser for " + std::to_string(channels) + " channels); re-export the model with train_diffusion");
    return it->second.to(torch::kFloat);
  };
  return {get("mean", {channels}), get("forward", {channels, channels}), get("inverse", {channels, channels})};
}

}  // namespace haar
