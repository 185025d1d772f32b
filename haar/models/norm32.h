#pragma once
// GroupNorm and LayerNorm that normalise in float32 whatever the activations' dtype, and keep their
// affine parameters in float32 (SD's GroupNorm32): with bf16 activations the statistics of a 32×32×320
// map lose too much in 8 mantissa bits. Their output has the input's dtype unless an output dtype is set
// (cast_keeping_norms_fp32 sets it): bf16 inference feeds them the float32 residual stream and wants
// bf16 out for the layers that follow. Parameter names (weight, bias) match torch.nn's, so state dicts
// load unchanged. In float32 they are exactly GroupNorm / LayerNorm.
#include <torch/torch.h>

namespace haar {

// What both norms share: float32 affine parameters named as torch.nn's, and the output dtype.
class Norm32Impl : public torch::nn::Module {
 public:
  void set_output_dtype(c10::optional<torch::Dtype> dtype) { output_dtype_ = dtype; }
  torch::Tensor weight, bias;

 protected:
  Norm32Impl(int channels, double eps);
  // The float32 result `y` of normalising `x`, in the output dtype.
  torch::Tensor emit(const torch::Tensor& y, const torch::Tensor& x) const { return y.to(output_dtype_.value_or(x.scalar_type())); }
  double eps_;

 private:
  c10::optional<torch::Dtype> output_dtype_;
};

class GroupNorm32Impl : public Norm32Impl {
 public:
  GroupNorm32Impl(int groups, int channels, double eps);
  torch::Tensor forward(const torch::Tensor& x);

 private:
  int groups_;
};
TORCH_MODULE(GroupNorm32);

class LayerNorm32Impl : public Norm32Impl {
 public:
  explicit LayerNorm32Impl(int dim, double eps = 1e-5);
  torch::Tensor forward(const torch::Tensor& x);
};
TORCH_MODULE(LayerNorm32);

// Casts `module` to `dtype` but keeps every GroupNorm32 / LayerNorm32 inside it in float32, with
// `dtype` as their output dtype.
void cast_keeping_norms_fp32(torch::nn::Module& module, torch::Dtype dtype);

}  // namespace haar
