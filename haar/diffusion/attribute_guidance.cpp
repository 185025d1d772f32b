#include "haar/diffusion/attribute_guidance.h"

#include <spdlog/spdlog.h>

#include "haar/core/error.h"
#include "haar/data/attributes.h"
#include "haar/diffusion/latent_normalizer.h"

namespace haar {

torch::Tensor allowed_classes(const CaptionAttributes& said) {
  torch::Tensor row = torch::ones({attribute_logits()}, torch::kBool);
  const std::uint32_t bits[] = {said.length, said.texture, said.bangs};
  const auto& heads = attribute_heads();
  for (std::size_t k = 0; k < heads.size(); ++k) {
    if (!bits[k]) continue;
    for (std::int64_t c = 0; c < heads[k].classes; ++c) row[heads[k].offset + c] = static_cast<bool>(bits[k] >> c & 1u);
  }
  return row;
}

torch::Tensor allowed_classes(const std::vector<std::string>& prompts) {
  std::vector<torch::Tensor> rows;
  for (const auto& p : prompts) rows.push_back(allowed_classes(parse_caption(p)));
  return rows.empty() ? torch::ones({0, attribute_logits()}, torch::kBool) : torch::stack(rows);
}

torch::Tensor attribute_log_prob_gradient(AttributeClassifierImpl& classifier, const torch::Tensor& x, double sigma, const torch::Tensor& mask,
                                          const torch::Tensor& allowed) {
  c10::InferenceMode normal(false);
  torch::AutoGradMode grad(true);
  const torch::Tensor xg = x.detach().to(torch::kFloat).clone().requires_grad_(true);
  const torch::Tensor logits = classifier.forward(xg, torch::full({x.size(0)}, sigma, xg.options().requires_grad(false)), mask.to(x.device()));
  const torch::Tensor lp = allowed_log_prob(logits, allowed.to(x.device())).sum();
  return torch::autograd::grad({lp}, {xg})[0].to(x.dtype());
}

DenoiseFn attribute_guided(DenoiseFn denoise, const AttributeGuidance& g, const torch::Tensor& allowed) {
  if (!g.active()) return denoise;
  if (!g.mask.defined()) throw ShapeError("attribute guidance: no guide mask given");
  return [denoise = std::move(denoise), g, allowed](const torch::Tensor& x, double sigma) {
    if (allowed.size(0) != x.size(0))
      throw ShapeError("attribute guidance: " + std::to_string(allowed.size(0)) + " rows of allowed classes for a batch of " +
                       std::to_string(x.size(0)));
    const torch::Tensor grad = attribute_log_prob_gradient(*g.classifier.ptr(), x, sigma, g.mask, allowed);
    return denoise(x, sigma) + grad * (g.scale * sigma * sigma);
  };
}

AttributeClassifier load_guidance_classifier(const std::filesystem::path& path, const LatentNormalizer& latents, torch::Device device) {
  LoadedClassifier c = load_attribute_classifier(path);
  if (c.latents_fingerprint != latents.fingerprint())
    throw ConfigError(path.string() + " was trained in another model's latent space (latents " + c.latents_fingerprint + ", this model's " +
                      latents.fingerprint() + "); train one for this model with train_classifier --model DIR");
  if (c.net->options().in_channels != latents.channels())
    throw ConfigError(path.string() + ": classifier reads " + std::to_string(c.net->options().in_channels) + " channels, the model has " +
                      std::to_string(latents.channels()));
  c.net->to(device);
  return c.net;
}

AttributeGuidance attribute_guidance(const std::filesystem::path& model_dir, const std::string& file, double scale, const LatentNormalizer& latents,
                                     torch::Device device) {
  AttributeGuidance g;
  if (scale == 0.0) return g;
  const std::filesystem::path path = file.empty() ? model_dir / kClassifierFile : std::filesystem::path(file);
  if (file.empty() && !std::filesystem::exists(path))
    throw ConfigError(fmt::format("--classifier-scale {}: ", scale) + model_dir.string() + " has no " + kClassifierFile +
                      "; train one with `train_classifier --model " + model_dir.string() +
                      "` and pass --classifier FILE, or use --classifier-scale 0");
  g.classifier = load_guidance_classifier(path, latents, device);
  g.scale = scale;
  return g;
}

}  // namespace haar
