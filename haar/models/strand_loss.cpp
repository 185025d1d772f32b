#include "haar/models/strand_loss.h"

#include <algorithm>

#include "haar/core/config.h"

namespace haar {

StrandLossWeights read_strand_loss_weights(ConfigReader c) {
  StrandLossWeights w;
  w.position = c.get_in_range("position", w.position, 0.0, 1e9);
  w.direction = c.get_in_range("direction", w.direction, 0.0, 1e9);
  w.curvature = c.get_in_range("curvature", w.curvature, 0.0, 1e9);
  w.kl = c.get_in_range("kl", w.kl, 0.0, 1e9);
  w.kl_warmup = c.get_in_range<std::int64_t>("kl_warmup", w.kl_warmup, 0, std::int64_t{1} << 40);
  c.finish();
  return w;
}

std::map<std::string, torch::Tensor> strand_vae_loss(const torch::Tensor& recon, const torch::Tensor& target,
                                                     const torch::Tensor& mu, const torch::Tensor& logvar,
                                                     const StrandLossWeights& w, std::int64_t step) {
  const double S = static_cast<double>(recon.size(1) - 1);
  const torch::Tensor d_hat = recon.diff(1, 1), d = target.diff(1, 1);
  const torch::Tensor pos = (recon - target).pow(2).sum(2).mean();
  const torch::Tensor dir = (1 - torch::cosine_similarity(d_hat, d, 2, 1e-8)).mean();
  const torch::Tensor curv = (d_hat.diff(1, 1) - d.diff(1, 1)).pow(2).sum(2).mean() * (S * S);
  const torch::Tensor kl = (-0.5 * (1 + logvar - mu.pow(2) - logvar.exp()).sum(1)).mean();
  const double ramp = w.kl_warmup > 0 ? std::min(1.0, static_cast<double>(step) / static_cast<double>(w.kl_warmup)) : 1.0;
  const torch::Tensor loss = w.position * pos + w.direction * dir + w.curvature * curv + w.kl * ramp * kl;
  return {{"loss", loss}, {"position", pos}, {"direction", dir}, {"curvature", curv}, {"kl", kl}};
}

}  // namespace haar
