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
  // Module::to is recursive: keep the norms' exact float32 values aside so the round trip through
  // `dtype` does not round their affine parameters.
  std::vector<std::pair<std::shared_ptr<torch::nn::Module>, std::vector<torch::Tensor>>> norms;
  for (const auto& m : module.modules())
    if (m->as<GroupNorm32Impl>() || m->as<LayerNorm32Impl>()) {
      std::vector<torch::Tensor> values;
      for (const auto& p : m->parameters(false)) values.push_back(p.detach().to(torch::kFloat, false, true));
      norms.emplace_back(m, std::move(values));
    }
  module.to(dtype);
  torch::NoGradGuard no_grad;
  for (auto& [m, values] : norms) {
    m->to(torch::kFloat);
    auto params = m->parameters(false);
    for (std::size_t i = 0; i < params.size(); ++i) params[i].copy_(values[i]);
  }
}

}  // namespace haar
