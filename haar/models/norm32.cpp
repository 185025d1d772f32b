#include "haar/models/norm32.h"

namespace haar {

GroupNorm32Impl::GroupNorm32Impl(int groups, int channels, double eps) : groups_(groups), eps_(eps) {
  weight = register_parameter("weight", torch::ones({channels}));
  bias = register_parameter("bias", torch::zeros({channels}));
}

torch::Tensor GroupNorm32Impl::forward(const torch::Tensor& x) {
  return torch::group_norm(x.to(torch::kFloat), groups_, weight.to(torch::kFloat), bias.to(torch::kFloat), eps_)
      .to(output_dtype_.value_or(x.scalar_type()));
}

LayerNorm32Impl::LayerNorm32Impl(int dim, double eps) : eps_(eps) {
  weight = register_parameter("weight", torch::ones({dim}));
  bias = register_parameter("bias", torch::zeros({dim}));
}

torch::Tensor LayerNorm32Impl::forward(const torch::Tensor& x) {
  return torch::layer_norm(x.to(torch::kFloat), {weight.size(0)}, weight.to(torch::kFloat), bias.to(torch::kFloat), eps_)
      .to(output_dtype_.value_or(x.scalar_type()));
}

void cast_keeping_norms_fp32(torch::nn::Module& module, torch::Dtype dtype) {
  // Module-by-module instead of the recursive Module::to, so the norms' float32 parameters are never
  // touched (a round trip through bf16 would round them).
  torch::NoGradGuard no_grad;
  for (const auto& m : module.modules()) {
    if (auto* g = m->as<GroupNorm32Impl>()) {
      g->set_output_dtype(dtype);
      continue;
    }
    if (auto* l = m->as<LayerNorm32Impl>()) {
      l->set_output_dtype(dtype);
      continue;
    }
    for (auto& p : m->parameters(false)) p.set_data(p.data().to(dtype));
    for (auto& t : m->buffers(false))
      if (t.is_floating_point()) t.set_data(t.data().to(dtype));
  }
}

}  // namespace haar
