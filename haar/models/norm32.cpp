#include "haar/models/norm32.h"

namespace haar {

Norm32Impl::Norm32Impl(int channels, double eps) : eps_(eps) {
  weight = register_parameter("weight", torch::ones({channels}));
  bias = register_parameter("bias", torch::zeros({channels}));
}

GroupNorm32Impl::GroupNorm32Impl(int groups, int channels, double eps) : Norm32Impl(channels, eps), groups_(groups) {}

torch::Tensor GroupNorm32Impl::forward(const torch::Tensor& x) {
  return emit(torch::group_norm(x.to(torch::kFloat), groups_, weight.to(torch::kFloat), bias.to(torch::kFloat), eps_), x);
}

LayerNorm32Impl::LayerNorm32Impl(int dim, double eps) : Norm32Impl(dim, eps) {}

torch::Tensor LayerNorm32Impl::forward(const torch::Tensor& x) {
  return emit(torch::layer_norm(x.to(torch::kFloat), {weight.size(0)}, weight.to(torch::kFloat), bias.to(torch::kFloat), eps_), x);
}

void cast_keeping_norms_fp32(torch::nn::Module& module, torch::Dtype dtype) {
  // Module-by-module instead of the recursive Module::to, so the norms' float32 parameters are never
  // touched (a round trip through bf16 would round them).
  torch::NoGradGuard no_grad;
  for (const auto& m : module.modules()) {
    if (auto* n = m->as<Norm32Impl>()) {
      n->set_output_dtype(dtype);
      continue;
    }
    for (auto& p : m->parameters(false)) p.set_data(p.data().to(dtype));
    for (auto& t : m->buffers(false))
      if (t.is_floating_point()) t.set_data(t.data().to(dtype));
  }
}

}  // namespace haar
