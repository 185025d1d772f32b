#pragma once
// EDM formulas as HAAR trains and samples with them (haar-python-reference.md §2, §5; Karras et al.
// 2022; k-diffusion). Scalar functions of the noise level σ; σ_d is the data standard deviation.
// Test vectors: §11.
#include <cstdint>
#include <vector>

namespace haar::edm {

// Preconditioning  D(x; σ) = c_skip·x + c_out·F(c_in·x, c_noise)
inline double c_skip(double sigma, double sigma_data) {
  return sigma_data * sigma_data / (sigma * sigma + sigma_data * sigma_data);
}
double c_out(double sigma, double sigma_data);  // σ·σ_d / √(σ² + σ_d²)
double c_in(double sigma, double sigma_data);   // 1 / √(σ² + σ_d²)

// What the network is told about σ: the raw σ (the reference, needed for its published weights) or
// EDM's ¼·ln σ.
enum class NoiseEmbedding { RawSigma, QuarterLogSigma };
double c_noise(double sigma, NoiseEmbedding mode);

// Loss weightings w(σ) of the F-space loss w·‖F − T‖²; the x0-space weight is w / c_out².
enum class Weighting { SoftMinSnr, MinSnr, Snr, Uniform };
// With SNR = σ_d²/σ²: soft-min-SNR (reference) (σ·σ_d)²/(σ² + σ_d²)² = c_out²·SNR/(1 + SNR)/σ_d²;
// min-SNR-γ c_out²·min(SNR, γ)/σ_d²; SNR c_out²·SNR/σ_d²; uniform 1 (EDM's λ).
double loss_weight(double sigma, double sigma_data, Weighting w, double gamma = 5.0);

// Karras schedule: σ_i = (σ_max^{1/ρ} + i/(N−1)·(σ_min^{1/ρ} − σ_max^{1/ρ}))^ρ, i = 0…N−1, then 0.
std::vector<double> karras_sigmas(int n, double sigma_min, double sigma_max, double rho = 7.0);

// Euler-ancestral split of a step σ → σ_next with η: σ_up = min(σ_next, η·√(σ_next²(σ² − σ_next²)/σ²)),
// σ_down = √(σ_next² − σ_up²).
struct AncestralStep {
  double sigma_down, sigma_up;
};
AncestralStep ancestral_step(double sigma, double sigma_next, double eta = 1.0);

// Training σ densities, as the inverse CDF of u ∈ [0, 1]:
// cosine-interpolated with both shifts 0 (the reference): σ = σ_d·tan((1−u)·atan(σ_max/σ_d) + u·atan(σ_min/σ_d));
double sigma_cosine_interpolated(double u, double sigma_data, double sigma_min = 1e-3, double sigma_max = 1e3);
// EDM log-normal: ln σ ~ N(p_mean, p_std²), given the standard-normal quantile z of u.
double sigma_log_normal(double z, double p_mean = -1.2, double p_std = 1.2);

}  // namespace haar::edm
