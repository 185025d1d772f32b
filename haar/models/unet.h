#pragma once
// The SD-v1 / latent-diffusion U-Net that HAAR denoises latent hair maps with
// (haar-python-reference.md §3): ResBlocks, SpatialTransformers (self-attention, cross-attention to a
// text context, GEGLU), σ embedding and skip wiring. Parameter names follow the reference layout
// (input_blocks.N.M…, middle_block, output_blocks, out, time_embed), so published weights load by name.
#include <torch/torch.h>

#include <filesystem>
#include <functional>
#include <string>
#include <vector>

#include "haar/core/precision.h"

namespace haar {

class ConfigReader;

struct UNetOptions {
  int in_channels = 64, out_channels = 64;
  int model_channels = 320;
  int num_res_blocks = 2;
  std::vector<int> attention_resolutions = {4, 2, 1};  // downsampling factors with a SpatialTransformer
  std::vector<int> channel_mult = {1, 2, 4, 4};
  int num_heads = 8;
  int transformer_depth = 1;
  int context_dim = 768;
  bool quarter_log_sigma = false;  // embed ¼·ln σ (EDM) instead of raw σ (the reference)
  // Also add the masked mean of the text tokens, through an MLP `label_emb` laid out like `time_embed`, to
  // the σ embedding: every ResBlock then sees the prompt, not only the SpatialTransformers (the pooled
  // text embedding of Imagen and SDXL). Off in the reference, whose weights have no label_emb.
  bool pooled_context = false;
  // Groups of every GroupNorm. The reference's 32 make the 32-channel full-resolution stage of small
  // networks an instance norm: each channel is rescaled to unit variance over the map, so no nonlinear
  // path can see how much energy a latent direction carries, i.e. whether it holds noise or strand
  // detail. Fewer groups keep the channels' relative scales. Parameter shapes do not depend on it.
  int norm_groups = 32;
  // A per-texel MLP (width 0 = none, the reference) beside the output conv: from each texel's input
  // latent, the U-Net's last features there and ¼·ln σ, it adds to the output through a zero-initialised
  // last layer. A texel's latent is one strand, and telling strand detail from noise at small σ is a
  // 64-d per-strand question; the 3×3 convolutions at full resolution are too narrow for it, while a
  // 512-wide per-texel MLP alone removes most of the noise (docs/eval/report.md, "A per-texel MLP").
  int texel_mlp_width = 0;
  int texel_mlp_depth = 3;  // hidden layers
  // Also add the masked mean of the text tokens, through a zero-initialised Linear `texel_text`, to the
  // MLP's first hidden layer: each texel's MLP is then told the prompt directly, as a per-texel model
  // conditioned on the texture class learns to generate that texture (docs/eval/report.md). Needs
  // texel_mlp_width > 0.
  bool texel_mlp_text = false;
  // Width of word embeddings (0 = none) that the text encoder appends to each token after its
  // context_dim channels, and that only the per-texel MLP reads: their masked mean enters the MLP's first
  // hidden layer through a zero-initialised Linear `texel_words`. Each word keeps its own vector there,
  // unmixed by attention and LayerNorm, where the jointly trained encoder's mean token made "curtain" and
  // "choppy" one vector. On the cpu model it did not make bangs follow (docs/eval/report.md, "Each word's own
  // vector into the per-texel MLP …"). Needs texel_mlp_width > 0 and the transformer encoder.
  int texel_mlp_words = 0;
  std::int64_t condition_dim() const { return context_dim + texel_mlp_words; }  // channels of a TextCondition
};

// Reads (and finishes) a `unet:` section.
UNetOptions read_unet_options(ConfigReader section);

// One block of the U-Net: children named "0", "1", … as the reference, each called with what it needs.
class EmbedSequentialImpl : public torch::nn::Module {
 public:
  using Call =
      std::function<torch::Tensor(const torch::Tensor& x, const torch::Tensor& emb, const torch::Tensor& context, const torch::Tensor& context_mask)>;
  void add(const std::shared_ptr<torch::nn::Module>& layer, Call call);
  torch::Tensor forward(torch::Tensor x, const torch::Tensor& emb, const torch::Tensor& context, const torch::Tensor& context_mask);

 private:
  std::vector<Call> calls_;
};
TORCH_MODULE(EmbedSequential);

// Inference precision: bf16 keeps the weights and each layer's activations in bfloat16, computes
// GroupNorm/LayerNorm and softmax in float32 (norm32.h, attention.cpp), keeps the residual stream and
// the skips in float32, and on CPU keeps the convolution weights pre-packed for oneDNN (packed_conv.h).
// Training stays float32.

class UNetImpl : public torch::nn::Module {
 public:
  explicit UNetImpl(const UNetOptions& options);
  // x [B, in, H, W] (H, W divisible by 2^(levels−1)); sigma [B]; context [B, L, condition_dim()];
  // context_mask [B, L] bool (true = real token) or undefined. Returns [B, out, H, W].
  torch::Tensor forward(const torch::Tensor& x, const torch::Tensor& sigma, const torch::Tensor& context, const torch::Tensor& context_mask = {});
  const UNetOptions& options() const { return options_; }
  void set_precision(Precision p);

  torch::nn::Sequential time_embed{nullptr};
  torch::nn::Sequential label_emb{nullptr};  // only with options.pooled_context
  torch::nn::ModuleList input_blocks{nullptr}, output_blocks{nullptr};
  EmbedSequential middle_block{nullptr};
  torch::nn::Sequential out{nullptr};
  torch::nn::Sequential texel_mlp{nullptr};  // only with options.texel_mlp_width > 0
  torch::nn::Linear texel_text{nullptr};     // only with options.texel_mlp_text
  torch::nn::Linear texel_words{nullptr};    // only with options.texel_mlp_words > 0

 private:
  UNetOptions options_;
};
TORCH_MODULE(UNet);

// Fills `unet` from a published HAAR checkpoint (`haar_diffusion.pth`, a torch.save pickle read natively)
// by name: its `model_ema` state dict (or `model` with use_ema = false). Strict: every key and shape must
// match the configured U-Net; errors name the file and the key.
void load_reference_unet(UNetImpl& unet, const std::filesystem::path& checkpoint, bool use_ema = true);

// Mean of the real tokens of a context [B, L, D] under its padding mask [B, L] (all real when undefined):
// [B, D] float32. The null condition's single zero token pools to zero.
torch::Tensor pooled_context(const torch::Tensor& context, const torch::Tensor& mask);

// What the per-texel MLP reads of σ: cos and sin of ¼·ln σ at octave frequencies 1, 2, 4, … [B, 16].
constexpr int kTexelSigmaFeatures = 16;
torch::Tensor texel_sigma_features(const torch::Tensor& sigma);

// Sinusoidal embedding of the noise level: [cos(σ f_k) …, sin(σ f_k) …], f_k = exp(−ln(10⁴)·k/half).
torch::Tensor sigma_embedding(const torch::Tensor& sigma, int dim);

}  // namespace haar
