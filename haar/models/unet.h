#pragma once
// The SD-v1 / latent-diffusion U-Net that HAAR denoises latent hair maps with
// (haar-python-reference.md §3): ResBlocks, SpatialTransformers (self-attention, cross-attention to a
// text context, GEGLU), σ embedding and skip wiring. Parameter names follow the reference layout
// (input_blocks.N.M…, middle_block, output_blocks, out, time_embed), so published weights load by name.
#include <torch/torch.h>

#include <filesystem>
#include <functional>
#include <map>
#include <string>
#include <vector>

#include "haar/core/precision.h"
#include "haar/io/torch_checkpoint.h"
#include "haar/models/norm32.h"
#include "haar/models/packed_conv.h"
#include "haar/models/texel_mlp.h"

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
  // The network is told ¼·ln σ (EDM's c_noise) instead of raw σ (the reference's); the denoiser computes
  // it (edm::c_noise), the U-Net embeds what it is given.
  bool quarter_log_sigma = false;
  // Groups of every GroupNorm. The reference's 32 make the 32-channel full-resolution stage of small
  // networks an instance norm: each channel is rescaled to unit variance over the map, so no nonlinear
  // path can see how much energy a latent direction carries, i.e. whether it holds noise or strand
  // detail. Fewer groups keep the channels' relative scales. Parameter shapes do not depend on it.
  int norm_groups = 32;
  // The per-texel MLP beside the output conv (texel_mlp.h): width 0 = none (the reference).
  int texel_mlp_width = 0;
  int texel_mlp_depth = 3;  // hidden layers
  // Also tell each texel's MLP the prompt: the pooled text tokens through a zero-initialised Linear
  // `texel_text` into its first hidden layer. A texel's MLP conditioned on the texture class learns to
  // generate that texture, while cross-attention at coarse resolutions reaches it only weakly. Needs
  // texel_mlp_width > 0.
  bool texel_mlp_text = false;
};

// Parameters of the U-Net these options build, counted without building it.
std::int64_t unet_parameter_count(const UNetOptions& o);

// Reads (and finishes) a `unet:` section; refuses a U-Net whose weights would not fit in memory.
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
  // x [B, in, H, W] (H, W divisible by 2^(levels−1)) = c_in·x_σ; noise_labels [B] = c_noise(σ), what the
  // network is told of σ (edm.h: σ itself, or ¼·ln σ with quarter_log_sigma); context [B, L, context_dim];
  // context_mask [B, L] bool (true = real token) or undefined. Returns [B, out, H, W].
  torch::Tensor forward(const torch::Tensor& x, const torch::Tensor& noise_labels, const torch::Tensor& context,
                        const torch::Tensor& context_mask = {});
  const UNetOptions& options() const { return options_; }
  void set_precision(Precision p);

  torch::nn::Sequential time_embed{nullptr};
  torch::nn::ModuleList input_blocks{nullptr}, output_blocks{nullptr};
  EmbedSequential middle_block{nullptr};
  torch::nn::Sequential out{nullptr};     // out.0 GroupNorm, out.1 SiLU, out.2 conv (zero-init)
  TexelMlp texel_mlp{nullptr};            // only with options.texel_mlp_width > 0
  torch::nn::Linear texel_text{nullptr};  // only with options.texel_mlp_text

 private:
  UNetOptions options_;
  GroupNorm32 out_norm_{nullptr};  // out.0 and out.2, whose features the per-texel MLP reads too
  PackedConv2d out_conv_{nullptr};
};
TORCH_MODULE(UNet);

// Fills `unet` from a published HAAR checkpoint (`haar_diffusion.pth`, a torch.save pickle read natively)
// by name: its `model_ema` state dict (or `model` with use_ema = false). Strict: every key and shape must
// match the configured U-Net; errors name the file and the key.
void load_reference_unet(UNetImpl& unet, const std::filesystem::path& checkpoint, bool use_ema = true);
// The U-Net state dict of a checkpoint in train.py's layout: `model_ema` (or `model`), keys without the
// prefix. IoError naming `source` when it has none.
std::map<std::string, CheckpointTensor> reference_unet_state_dict(const Checkpoint& checkpoint, const std::string& source, bool use_ema);

// Sinusoidal embedding of the noise level: [cos(σ f_k) …, sin(σ f_k) …], f_k = exp(−ln(10⁴)·k/half).
torch::Tensor sigma_embedding(const torch::Tensor& sigma, int dim);

}  // namespace haar
