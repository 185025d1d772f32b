#include "haar/models/norm32.h"

namespace haar {

GroupNorm32Impl::GroupNorm32Impl(int groups, int channels, double eps) : groups_(groups), eps_(eps) {
  weight = register_parameter("weight", torch::ones({channels}));
  bias = register_parameter("bias", torch::zeros({channels}));
}

torch::Tensor GroupNorm32Impl::forward(const torch::Tensor& x) {
  return torch::group_norm(x.to(torch::kFloat), groups_, weight.to(torch::kFloat), bias.to(torch::kFloat), eps_).to(x.scalar_type());
}

LayerNorm32Impl::LayerNorm32Impl(int dim, double eps) : eps_(eps) {
  weight = register_parameter("weight", torch::ones({dim}));
  bias = register_parameter("bias", torch::zeros({dim}));
}

torch::Tensor LayerNorm32Impl::forward(const torch::Tensor& x) {
  return torch::layer_norm(x.to(torch::kFloat), {weight.size(0)}, weight.to(torch::kFloat), bias.to(torch::kFloat), eps_)
      .to(x.scalar_type());
}

void cast_keeping_norms_fp32(torch::nn::Module& module, torch::Dtype dtype) {
  module.to(dtype);
  for (const auto& m : module.modules())
    if (m->as<GroupNorm32Impl>() || m->as<LayerNorm32Impl>()) m->to(torch::kFloat);
}

}  // namespace haar
