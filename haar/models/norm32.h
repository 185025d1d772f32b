#pragma once
// GroupNorm and LayerNorm that normalise in float32 whatever the activations' dtype, and keep their
// affine parameters in float32 (SD's GroupNorm32): with bf16 activations the statistics of a 32×32×320
// map lose too much in 8 mantissa bits. Their output has the input's dtype unless an output dtype is set
// (cast_keeping_norms_fp32 sets it): bf16 inference feeds them the float32 residual stream and wants
// bf16 out for the layers that follow. Parameter names (weight, bias) match torch.nn's, so state dicts
// load unchanged. In float32 they are exactly GroupNorm / LayerNorm.
#include <torch/torch.h>

namespace haar {

class GroupNorm32Impl : public torch::nn::Module {
 public:
  GroupNorm32Impl(int groups, int channels, double eps);
  torch::Tensor forward(const torch::Tensor& x);
  void set_output_dtype(c10::optional<torch::Dtype> dtype) { output_dtype_ = dtype; }
  torch::Tensor weight, bias;

 private:
  int groups_;
  double eps_;
  c10::optional<torch::Dtype> output_dtype_;
};
TORCH_MODULE(GroupNorm32);

class LayerNorm32Impl : public torch::nn::Module {
 public:
  explicit LayerNorm32Impl(int dim, double eps = 1e-5);
  torch::Tensor forward(const torch::Tensor& x);
  void set_output_dtype(c10::optional<torch::Dtype> dtype) { output_dtype_ = dtype; }
  torch::Tensor weight, bias;

 private:
  double eps_;
  c10::optional<torch::Dtype> output_dtype_;
};
TORCH_MODULE(LayerNorm32);

// Casts `module` to `dtype` but keeps every GroupNorm32 / LayerNorm32 inside it in float32, with
// `dtype` as their output dtype.
void cast_keeping_norms_fp32(torch::nn::Module& module, torch::Dtype dtype);

}  // namespace haar
