#include "haar/models/token_mean.h"

namespace haar {

torch::Tensor token_mean(const torch::Tensor& context, const torch::Tensor& mask) {
  if (!mask.defined()) return context.to(torch::kFloat).mean(1);
  const torch::Tensor w = mask.to(torch::kFloat).unsqueeze(-1);
  return (context.to(torch::kFloat) * w).sum(1) / w.sum(1).clamp_min(1.0);
}

}  // namespace haar
