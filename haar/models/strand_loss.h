#pragma once
// Training losses of the strand VAE, in the model's units (strands × input_scale):
//   L = w_pos·mean_k‖x̂_k − x_k‖² + w_dir·mean_k(1 − cos(d̂_k, d_k)) + w_curv·mean_k‖Δd̂_k − Δd_k‖²·S²
//       + w_kl·min(1, step/warmup)·mean_b KL(q(z|x) ‖ N(0, I))
// with d_k the segment vectors, Δ the difference along the strand and S = P − 1 (so the curvature term
// compares turning per segment, not per metre).
#include <torch/torch.h>

#include <cstdint>
#include <map>
#include <string>

namespace haar {

class ConfigReader;

struct StrandLossWeights {
  double position = 1.0;
  double direction = 0.1;
  double curvature = 0.1;
  double kl = 1e-5;
  std::int64_t kl_warmup = 2000;  // steps over which the KL weight ramps from 0
};

StrandLossWeights read_strand_loss_weights(ConfigReader section);

// recon, target [B, P, 3] already scaled; mu, logvar [B, latent]. Returns "loss" and each term.
std::map<std::string, torch::Tensor> strand_vae_loss(const torch::Tensor& recon, const torch::Tensor& target,
                                                     const torch::Tensor& mu, const torch::Tensor& logvar,
                                                     const StrandLossWeights& w, std::int64_t step);

}  // namespace haar
