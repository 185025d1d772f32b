#pragma once
// Attention building blocks of the latent-diffusion layout, shared by the U-Net's SpatialTransformers
// and the text transformer: multi-head (cross-)attention with a key padding mask, and the GEGLU
// feed-forward. Parameter names follow the reference (to_q/to_k/to_v/to_out.0, net.0.proj, net.2).
#include <torch/torch.h>

namespace haar {

// Keys to_q, to_k, to_v (no bias), to_out.0. Heads split channels as head·d_head + d.
struct CrossAttentionImpl : torch::nn::Module {
  CrossAttentionImpl(int query_dim, int context_dim, int heads);
  // x [B, N, C]; context [B, L, Cc] (x itself for self-attention); mask [B, L] bool (true = attend) or
  // undefined. Matmul-softmax on LibTorch 1.x, scaled_dot_product_attention on 2.x.
  torch::Tensor forward(const torch::Tensor& x, const torch::Tensor& context, const torch::Tensor& mask);
  int heads;
  torch::nn::Linear to_q{nullptr}, to_k{nullptr}, to_v{nullptr};
  torch::nn::Sequential to_out{nullptr};
};
TORCH_MODULE(CrossAttention);

// GEGLU feed-forward: net.0.proj C -> 8C, [a | g] -> a·GELU(g), net.2 4C -> C.
struct FeedForwardImpl : torch::nn::Module {
  explicit FeedForwardImpl(int dim);
  torch::Tensor forward(const torch::Tensor& x) { return net->forward(x); }
  torch::nn::Sequential net{nullptr};
};
TORCH_MODULE(FeedForward);

}  // namespace haar
