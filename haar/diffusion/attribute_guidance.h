#pragma once
// Classifier guidance by hairstyle attributes (Dhariwal & Nichol 2021, in EDM's terms): the score of
// p(x | y) is that of p(x) plus ∇ₓ log p(y | x), and D(x; σ) = x + σ²·∇ₓ log p(x), so
//   D_y(x; σ) = D(x; σ) + s·σ²·∇ₓ log p(y | x_σ, σ),
// with p from an attribute classifier trained on noisy maps (haar/models/attribute_classifier.h) and y
// "each head's class is one the prompt allows" (what haar/text/captions.h reads from it). It steers
// what the EDM loss does not teach the denoiser to take from the text: texture above all.
#include <torch/torch.h>

#include <filesystem>
#include <string>
#include <vector>

#include "haar/diffusion/sampling.h"
#include "haar/models/attribute_classifier.h"
#include "haar/text/captions.h"

namespace haar {

struct LatentNormalizer;

struct AttributeGuidance {
  AttributeClassifier classifier{nullptr};
  double scale = 0.0;  // s; 0 = off
  torch::Tensor mask;  // [P, P] bool: the guide texels (what the classifier pools over)
  bool active() const { return classifier && scale != 0.0; }
};

// Classes a caption allows, per head, as a [attribute_logits()] bool row: the stated values, or all of a
// head's classes where it states nothing.
torch::Tensor allowed_classes(const CaptionAttributes& said);
torch::Tensor allowed_classes(const std::vector<std::string>& prompts);  // [N, K]

// ∇ₓ log p(allowed | x, σ) for x [B, C, P, P]; works under InferenceMode (it records its own graph).
torch::Tensor attribute_log_prob_gradient(AttributeClassifierImpl& classifier, const torch::Tensor& x, double sigma, const torch::Tensor& mask,
                                          const torch::Tensor& allowed);

// `denoise` with the guidance term added; allowed [B, K] are the rows' classes.
DenoiseFn attribute_guided(DenoiseFn denoise, const AttributeGuidance& guidance, const torch::Tensor& allowed);

// The classifier at `path`, refused (ConfigError) when it was trained in another latent space than
// `latents`', on `device`.
AttributeClassifier load_guidance_classifier(const std::filesystem::path& path, const LatentNormalizer& latents, torch::Device device);

// What the tools' --classifier / --classifier-scale flags mean: off at scale 0; otherwise the classifier
// `file`, or the model directory's classifier.safetensors when `file` is empty (ConfigError when there
// is none). The mask is left for the sampler to fill in from its guide grid.
inline constexpr const char* kClassifierFile = "classifier.safetensors";
AttributeGuidance attribute_guidance(const std::filesystem::path& model_dir, const std::string& file, double scale, const LatentNormalizer& latents,
                                     torch::Device device);

}  // namespace haar
