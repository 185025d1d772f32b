#pragma once
// The prompt as one vector: the mean of a context's real tokens, what the per-texel MLP (texel_mlp.h)
// and the prior mean (prior_mean.h) read of the text.
#include <torch/torch.h>

namespace haar {

// context [B, L, D], mask [B, L] bool (true = real token; undefined = all real) → [B, D] float32. The null
// condition's single zero token pools to zero.
torch::Tensor token_mean(const torch::Tensor& context, const torch::Tensor& mask);

}  // namespace haar
