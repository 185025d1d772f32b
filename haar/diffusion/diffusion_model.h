#pragma once
// The text-conditioned latent diffusion model as a unit: the U-Net (with EDM preconditioning), the text
// source, the latent normalisation and the strand VAE whose latent space it works in. A model directory
// (what train_diffusion writes and haar_sample/haar_edit/haar_eval read) holds
//   model.yaml              the `model:` section it was trained with, plus latents.scale, and
//                           `sampling.cfg_scale`, the guidance it is meant to be sampled with
//   latents.safetensors     the raw ↔ normalised latent map (latent_normalizer.h)
//   diffusion.safetensors   EMA weights of the U-Net ("unet.…") and of the text transformer ("text.…")
//   vae.safetensors         the strand VAE
//   vocab.txt               WordPiece vocabulary (transformer and torchscript text sources)
//   text_encoder.pt         TorchScript text encoder (torchscript source only)
//   embeddings.safetensors  caption embeddings (precomputed source only)
// The minilm source reads the installed all-MiniLM-L6-v2 (minilm.h), whose weights' SHA-256 model.yaml
// records (model.text.encoder_sha256).
// With the text source `none` (an imported model, import_checkpoint.h) it samples condition files only.
#include <torch/torch.h>

#include <filesystem>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "haar/diffusion/denoiser.h"
#include "haar/diffusion/latent_normalizer.h"
#include "haar/models/prior_mean.h"
#include "haar/models/strand_vae.h"
#include "haar/models/unet.h"
#include "haar/text/text_condition.h"
#include "haar/text/text_transformer.h"

namespace haar {

class ConfigReader;
class WordPieceTokenizer;
class PrecomputedEmbeddings;
class TorchScriptTextEncoder;
class MiniLMTextEncoder;

enum class TextSource { Transformer, Precomputed, TorchScript, None, MiniLM };

struct DiffusionModelConfig {
  UNetOptions unet;
  TextSource text = TextSource::Transformer;
  TextTransformerOptions transformer;  // text = transformer
  std::string vocab;                   // vocab.txt; empty = built from the dataset's captions (training)
  std::string embeddings;              // text = precomputed: caption embeddings file
  std::string torchscript;             // text = torchscript: scripted encoder file
  int max_tokens = 64;                 // tokenizer truncation (torchscript)
  std::string encoder_sha256;          // text = minilm: the encoder weights' SHA-256 (set when training)
  DenoiserOptions denoiser;
  int guide_resolution = 32;  // P: the latent map is P×P guide texels
  LatentNormalization normalization = LatentNormalization::Scale;
  double latent_scale = 0.0;   // scale mode: latents·scale have standard deviation σ_data; 0 = measure
  double whiten_floor = 1e-4;  // whiten mode: eigenvalue floor, relative to the largest
  PriorMeanOptions prior;      // the text-conditioned data mean (prior_mean.h); rank 0 = none
  LatentNormalizer normalizer;  // the raw ↔ normalised map (measured at training, stored in latents.safetensors)
  // The strand codec the latents belong to (`codec:`, written with the model): checked against
  // vae.safetensors on load, so a VAE of other settings (an input_scale that does not match its weights)
  // is an error, not a silently wrong decoding. Unset in directories written before the key existed.
  std::optional<StrandVAEOptions> codec;
};

// Reads (and finishes) a `model:` section (unet, text, denoiser, latents).
DiffusionModelConfig read_diffusion_model_config(ConfigReader section);
// The `model:` section as YAML (what model.yaml stores).
std::string diffusion_model_yaml(const DiffusionModelConfig& c);

// The training loss and its terms: `denoising`, the masked, weighted EDM loss (denoiser.h), and `prior`,
// the prior mean's regression loss (prior_mean.h; undefined without a prior mean), which never enters D;
// total = denoising + prior.loss_weight·prior. `prior_only` skips the U-Net: total = the prior term.
struct DiffusionLoss {
  torch::Tensor total, denoising, prior;
};

// The trainable network: U-Net plus, for the transformer source, the jointly trained text encoder, and
// optionally the prior mean.
class HaarDiffusionImpl : public torch::nn::Module {
 public:
  HaarDiffusionImpl(const DiffusionModelConfig& c, std::int64_t vocab_size);
  UNet unet{nullptr};
  TextTransformer text{nullptr};
  PriorMean prior{nullptr};
  TextTransformer prior_text{nullptr};  // model.prior.text: own
  // text = minilm with unet.context_dim ≠ 384: the trained map from the frozen encoder's token states to
  // the width the U-Net cross-attends to.
  torch::nn::Linear context_proj{nullptr};

  const DiffusionModelConfig& config() const { return config_; }

  // The condition of tokens (transformer source): `text`'s encoding, plus prior_text's where there is one.
  TextCondition encode_tokens(const torch::Tensor& ids, const torch::Tensor& mask);
  // The minilm encoder's condition as the U-Net reads it: through context_proj where there is one (padding
  // stays zero), else unchanged; training and sampling both pass through here.
  TextCondition project_text(const TextCondition& c);
  // μ(c), the prior mean of c (needs `prior`): what prior_mean.h's forward gives on the
  // encoding the prior reads (TextCondition::prior_view with its own encoder, else `context`).
  torch::Tensor prior_mean(const TextCondition& c);

  // D(x; σ, c) for x [B, C, P, P] (normalised latents), sigma [B].
  torch::Tensor denoise(const torch::Tensor& x, const torch::Tensor& sigma, const TextCondition& c);
  DiffusionLoss losses(const torch::Tensor& x0, const torch::Tensor& noise, const torch::Tensor& sigma, const TextCondition& c,
                       const torch::Tensor& mask, bool prior_only = false);
  torch::Tensor loss(const torch::Tensor& x0, const torch::Tensor& noise, const torch::Tensor& sigma, const TextCondition& c,
                     const torch::Tensor& mask) {
    return losses(x0, noise, sigma, c, mask).total;
  }

 private:
  DiffusionModelConfig config_;
};
TORCH_MODULE(HaarDiffusion);

// A loaded model directory, ready to turn prompts into conditions and denoise.
class DiffusionModel {
 public:
  DiffusionModel(const std::filesystem::path& dir, torch::Device device);
  ~DiffusionModel();
  DiffusionModel(DiffusionModel&&) noexcept;

  const std::filesystem::path& dir() const { return dir_; }
  const DiffusionModelConfig& config() const { return config_; }
  HaarDiffusion& net() { return net_; }
  StrandVAE& vae() { return vae_; }
  torch::Device device() const { return device_; }

  // Inference precision of the U-Net (unet.h) and of the strand decoder (strand_vae.h); the text
  // encoder and the strand encoder stay float32.
  // On a CPU whose bf16 products accumulate in bf16 (cpu_bf16_accumulates_in_fp32) it runs, and warns
  // that it drifts about 10 % from fp32 there.
  void set_precision(Precision p);

  // The guidance scale the model is meant to be sampled with (model.yaml `sampling.cfg_scale`; 1.5,
  // the reference's, for directories written before the key existed).
  double cfg_scale() const { return cfg_scale_; }
  // The prior mean's guidance scale it is meant to be sampled with (`sampling.prior_cfg_scale`,
  // GenerateOptions::prior_cfg_scale; unset where absent).
  std::optional<double> prior_cfg_scale() const { return prior_cfg_scale_; }
  // The σ below which that guidance stops (`sampling.prior_sigma_min`, GenerateOptions::prior_sigma_min; 0).
  double prior_sigma_min() const { return prior_sigma_min_; }

  // Conditions of prompts (empty prompts are refused with ConfigError).
  TextCondition encode(const std::vector<std::string>& prompts);
  std::int64_t context_dim() const { return config_.unet.context_dim; }

 private:
  std::filesystem::path dir_;
  DiffusionModelConfig config_;
  double cfg_scale_ = 1.5;
  std::optional<double> prior_cfg_scale_;
  double prior_sigma_min_ = 0.0;
  torch::Device device_;
  HaarDiffusion net_{nullptr};
  StrandVAE vae_{nullptr};
  std::unique_ptr<WordPieceTokenizer> tokenizer_;
  std::unique_ptr<PrecomputedEmbeddings> embeddings_;
  std::unique_ptr<TorchScriptTextEncoder> torchscript_;
  std::unique_ptr<MiniLMTextEncoder> minilm_;
};

// Text of prompts through a tokenizer and the model's text transformers (training and sampling share it).
TextCondition encode_with_transformer(HaarDiffusionImpl& net, const WordPieceTokenizer& tokenizer, const std::vector<std::string>& prompts,
                                      torch::Device device);

// Writes a model directory atomically enough for readers: each file is replaced atomically; model.yaml
// last, so a directory with model.yaml is complete. cfg_scale is stored as the model's guidance scale,
// the VAE's settings as `codec:`; `origin` is model.yaml's first comment.
void save_diffusion_model(const std::filesystem::path& dir, const DiffusionModelConfig& c, HaarDiffusionImpl& ema,
                          const std::filesystem::path& vae_file, const std::filesystem::path& vocab_file, double cfg_scale,
                          const std::string& origin = "written by train_diffusion");

}  // namespace haar
