#pragma once
// A per-texel MLP beside the U-Net's output convolution (UNetOptions::texel_mlp_width; not in the
// reference). A texel's latent is one strand, and telling strand detail from noise at small σ is a 64-d
// question about that strand alone, which the 3×3 convolutions at full resolution are too narrow for. From
// each texel's input latent, the U-Net's last features there and ¼·ln σ, it adds its output to the
// U-Net's through a zero-initialised last layer, so a warm start from a model without it samples as before.
// Its Linear layers are its children "0", "2", … (SiLU between them), as an nn::Sequential names them.
#include <torch/torch.h>

#include <vector>

namespace haar {

// What the MLP reads of the noise level, given q = ¼·ln σ [B] (edm::c_noise, quarter-log): cos and sin of
// q at octave frequencies 1, 2, 4, … [B, 16]; octaves of ln σ resolve the small noise levels that a
// raw-σ sinusoid barely separates.
constexpr int kTexelSigmaFeatures = 16;
torch::Tensor texel_sigma_features(const torch::Tensor& quarter_log_sigma);

class TexelMlpImpl : public torch::nn::Module {
 public:
  // `inputs` channels per texel (besides the σ features), `depth` hidden layers of `width`.
  TexelMlpImpl(int inputs, int width, int depth, int outputs);
  // per_texel [B, inputs, H, W]; quarter_log_sigma [B] = ¼·ln σ; hidden_bias [B, width] added to the first hidden layer's
  // pre-activation (what the MLP is told of the prompt), or undefined. Computes in the weights' dtype;
  // returns [B, outputs, H, W] float32.
  torch::Tensor forward(const torch::Tensor& per_texel, const torch::Tensor& quarter_log_sigma, const torch::Tensor& hidden_bias = {});
  int width() const { return width_; }

 private:
  std::vector<torch::nn::Linear> layers_;
  int width_;
};
TORCH_MODULE(TexelMlp);

}  // namespace haar
