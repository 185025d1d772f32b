#pragma once
// A classifier of hairstyle attributes (length, texture, bangs) from a noisy latent guide map, for
// classifier guidance (Dhariwal & Nichol 2021) of the diffusion sampler. The EDM loss gives the texture
// word almost no training signal (docs/eval/report.md, "class worth"), so the denoiser draws texture
// nearly unconditionally; a classifier trained with cross-entropy on noisy maps learns exactly what
// the denoiser does not, and ∇ₓ log p(class | x_σ) steers a sample toward what the prompt states.
//
// Input: the diffusion model's normalised map x_σ [B, C, P, P] (zero off the scalp) at noise σ [B].
// Like EDM's c_in, x is divided by √(σ² + σ_d²); ¼·ln σ enters every stage as a FiLM scale and shift.
// Texture and length are properties of each strand, so a per-texel 1×1 stage reads the strands first;
// two 3×3 stages at 1/2 and 1/4 resolution see where strands lie (bangs), then a masked mean over the
// scalp pools the evidence of all texels. Output: the heads' logits side by side, [B, sum of classes].
#include <torch/torch.h>

#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

namespace haar {

class ConfigReader;

struct AttributeClassifierOptions {
  int in_channels = 64;     // the diffusion model's latent channels
  int width = 64;           // channels of the 1×1 and half-resolution stages; the quarter-resolution stage has 2×
  double sigma_data = 0.5;  // the diffusion model's σ_data
};

// Reads (and finishes) a `classifier:` section (width; the rest comes from the diffusion model).
AttributeClassifierOptions read_attribute_classifier_options(ConfigReader section);

// The heads, in logit order: name, first logit, classes (the enums of haar/data/attributes.h).
struct AttributeHead {
  std::string name;
  std::int64_t offset, classes;
};
const std::vector<AttributeHead>& attribute_heads();
std::int64_t attribute_logits();  // total classes over all heads

class AttributeClassifierImpl : public torch::nn::Module {
 public:
  explicit AttributeClassifierImpl(const AttributeClassifierOptions& o);
  // x [B, C, P, P], sigma [B], mask [P, P] or [B, 1, P, P] bool → logits [B, attribute_logits()].
  torch::Tensor forward(const torch::Tensor& x, const torch::Tensor& sigma, const torch::Tensor& mask);
  const AttributeClassifierOptions& options() const { return options_; }

 private:
  AttributeClassifierOptions options_;
  torch::nn::Linear embed{nullptr};
  torch::nn::Conv2d stem1{nullptr}, stem2{nullptr}, half1{nullptr}, half2{nullptr}, quarter1{nullptr}, quarter2{nullptr};
  torch::nn::Linear film_stem{nullptr}, film_half{nullptr}, film_quarter{nullptr};
  torch::nn::Linear hidden{nullptr}, logits{nullptr};
};
TORCH_MODULE(AttributeClassifier);

// Log-probability that each head's class is one of the allowed ones, summed over heads:
// logits [B, K], allowed [B, K] bool with every head having at least one allowed class. A head whose
// classes are all allowed adds exactly 0, so unstated attributes do not steer.
torch::Tensor allowed_log_prob(const torch::Tensor& logits, const torch::Tensor& allowed);

// Mean cross-entropy over heads: logits [B, K], labels [B, heads] int64 class per head.
torch::Tensor attribute_cross_entropy(const torch::Tensor& logits, const torch::Tensor& labels);

// A classifier file (safetensors: weights plus options and the fingerprint of the latent normalisation
// it was trained in, as metadata). load throws IoError for a file that is not one.
void save_attribute_classifier(const std::filesystem::path& path, AttributeClassifierImpl& net, const std::string& latents_fingerprint);
struct LoadedClassifier {
  AttributeClassifier net{nullptr};
  std::string latents_fingerprint;
};
LoadedClassifier load_attribute_classifier(const std::filesystem::path& path);

}  // namespace haar
