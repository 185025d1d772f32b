#include "haar/diffusion/edm.h"

#include <algorithm>
#include <cmath>

#include "haar/core/error.h"

namespace haar::edm {

double c_out(double sigma, double sigma_data) {
  return sigma * sigma_data / std::sqrt(sigma * sigma + sigma_data * sigma_data);
}

double c_in(double sigma, double sigma_data) { return 1.0 / std::sqrt(sigma * sigma + sigma_data * sigma_data); }

double c_noise(double sigma, NoiseEmbedding mode) {
  return mode == NoiseEmbedding::RawSigma ? sigma : 0.25 * std::log(sigma);
}

double loss_weight(double sigma, double sigma_data, Weighting w, double gamma) {
  const double s2 = sigma * sigma, d2 = sigma_data * sigma_data;
  // x0-space weights λ(σ) of ‖D − x0‖², in units of 1/σ_d²: soft-min-SNR is SNR/(1 + SNR), a soft
  // min(SNR, 1). The F-space target is (x0 − c_skip·x)/c_out, so the F-space weight is λ·c_out².
  const double cout2 = s2 * d2 / (s2 + d2);
  const double snr = d2 / s2;
  switch (w) {
    case Weighting::SoftMinSnr: return cout2 * snr / (1.0 + snr) / d2;  // = (σ·σ_d)² / (σ² + σ_d²)²
    case Weighting::MinSnr: return cout2 * std::min(snr, gamma) / d2;
    case Weighting::Snr: return cout2 * snr / d2;
    case Weighting::Uniform: return 1.0;  // EDM's own λ = 1/c_out²
  }
  return 1.0;
}

std::vector<double> karras_sigmas(int n, double sigma_min, double sigma_max, double rho) {
  if (n < 1 || !(sigma_min > 0) || !(sigma_max > sigma_min))
    throw ConfigError("karras_sigmas: need n >= 1 and 0 < sigma_min < sigma_max");
  std::vector<double> s(static_cast<std::size_t>(n) + 1, 0.0);
  const double a = std::pow(sigma_max, 1.0 / rho), b = std::pow(sigma_min, 1.0 / rho);
  for (int i = 0; i < n; ++i) {
    const double t = n == 1 ? 0.0 : static_cast<double>(i) / (n - 1);
    s[static_cast<std::size_t>(i)] = std::pow(a + t * (b - a), rho);
  }
  return s;
}

AncestralStep ancestral_step(double sigma, double sigma_next, double eta) {
  if (sigma_next <= 0) return {0.0, 0.0};
  const double up = std::min(sigma_next, eta * std::sqrt(sigma_next * sigma_next * (sigma * sigma - sigma_next * sigma_next) /
                                                         (sigma * sigma)));
  return {std::sqrt(sigma_next * sigma_next - up * up), up};
}

double sigma_cosine_interpolated(double u, double sigma_data, double sigma_min, double sigma_max) {
  const double hi = std::atan(sigma_max / sigma_data), lo = std::atan(sigma_min / sigma_data);
  return sigma_data * std::tan((1.0 - u) * hi + u * lo);
}

double sigma_log_normal(double z, double p_mean, double p_std) { return std::exp(p_mean + p_std * z); }

}  // namespace haar::edm
