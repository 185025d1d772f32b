#include "haar/models/texel_mlp.h"

#include <string>

namespace haar {

torch::Tensor texel_sigma_features(const torch::Tensor& quarter_log_sigma) {
  const torch::Tensor args = quarter_log_sigma.to(torch::kFloat).unsqueeze(1) *
                             torch::pow(2.0, torch::arange(kTexelSigmaFeatures / 2, quarter_log_sigma.options().dtype(torch::kFloat))).unsqueeze(0);
  return torch::cat({torch::cos(args), torch::sin(args)}, 1);
}

TexelMlpImpl::TexelMlpImpl(int inputs, int width, int depth, int outputs) : width_(width) {
  int in = inputs + kTexelSigmaFeatures;
  for (int i = 0; i <= depth; ++i) {
    const int out = i < depth ? width : outputs;
    layers_.push_back(register_module(std::to_string(2 * i), torch::nn::Linear(in, out)));
    in = out;
  }
  torch::NoGradGuard no_grad;
  for (auto& p : layers_.back()->parameters()) p.zero_();
}

torch::Tensor TexelMlpImpl::forward(const torch::Tensor& per_texel, const torch::Tensor& quarter_log_sigma, const torch::Tensor& hidden_bias) {
  const auto dtype = layers_.front()->weight.scalar_type();
  const std::int64_t B = per_texel.size(0), H = per_texel.size(2), W = per_texel.size(3);
  const torch::Tensor s = texel_sigma_features(quarter_log_sigma).to(dtype).view({B, kTexelSigmaFeatures, 1, 1}).expand({B, kTexelSigmaFeatures, H, W});
  const torch::Tensor rows = torch::cat({per_texel.to(dtype), s}, 1).permute({0, 2, 3, 1}).reshape({B * H * W, -1});
  torch::Tensor t = layers_.front()->forward(rows);
  if (hidden_bias.defined()) t = (t.view({B, H * W, -1}) + hidden_bias.to(dtype).unsqueeze(1)).view({B * H * W, -1});
  for (std::size_t i = 1; i < layers_.size(); ++i) t = layers_[i]->forward(torch::silu(t));
  return t.to(torch::kFloat).view({B, H, W, -1}).permute({0, 3, 1, 2});
}

}  // namespace haar
