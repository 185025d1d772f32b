#pragma once
// EDM's preconditioning scalings (edm.h) for a batch of noise levels at once, on σ's device:
//   c_skip = σ_d² / (σ² + σ_d²),  c_out = σ·σ_d / √(σ² + σ_d²),  c_in = 1 / √(σ² + σ_d²).
#include <torch/torch.h>

namespace haar {

struct EdmScalings {
  torch::Tensor skip, out, in;  // each shaped like σ
};
EdmScalings edm_scalings(const torch::Tensor& sigma, double sigma_data);

}  // namespace haar
