#pragma once
// GroupNorm and LayerNorm that normalise in float32 whatever the activations' dtype, and keep their
// affine parameters in float32 (SD's GroupNorm32): with bf16 activations the statistics of a 32×32×320
// map lose too much in 8 mantissa bits. Parameter names (weight, bias) match torch.nn's, so state dicts
// load unchanged. In float32 they are exactly GroupNorm / LayerNorm.
#include <torch/torch.h>

namespace haar {

class GroupNorm32Impl : public torch::nn::Module {
 public:
  GroupNorm32Impl(int groups, int channels, double eps);
  torch::Tensor forward(const torch::Tensor& x);
  torch::Tensor weight, bias;

 private:
  int groups_;
  double eps_;
};
TORCH_MODULE(GroupNorm32);

class LayerNorm32Impl : public torch::nn::Module {
 public:
  explicit LayerNorm32Impl(int dim, double eps = 1e-5);
  torch::Tensor forward(const torch::Tensor& x);
  torch::Tensor weight, bias;

 private:
  double eps_;
};
TORCH_MODULE(LayerNorm32);

// Casts `module` to `dtype` but keeps every GroupNorm32 / LayerNorm32 inside it in float32.
void cast_keeping_norms_fp32(torch::nn::Module& module, torch::Dtype dtype);

}  // namespace haar
