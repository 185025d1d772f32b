#pragma once
// EDM formulas as HAAR trains and samples with them (haar-python-reference.md §2, §5; Karras et al.
// 2022; k-diffusion). Each formula exists once, here, and is the one that runs: the functions of σ are
// templates over `double` (one noise level) and `torch::Tensor` (a batch of them, on σ's device), so the
// denoiser, the trainer and the samplers call the same code the tests check against the reference's
// numbers (tests/test_edm.cpp, §11). σ_d is the data standard deviation.
//
// The templates reach the math functions by unqualified calls: std:: for doubles, ADL (at::) for
// tensors; this header therefore needs no LibTorch include, and it lives in core because the U-Net
// (models) and the denoiser and samplers (diffusion) both call it.
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <type_traits>
#include <vector>

namespace haar::edm {

namespace detail {
inline double min_with(double x, double cap) { return std::min(x, cap); }
template <class T>
T min_with(const T& x, double cap) {
  return x.clamp_max(cap);
}
inline double ones_like(double) { return 1.0; }
// An integer σ would compute every ratio in integer arithmetic.
template <class T>
constexpr bool real_valued = !std::is_integral_v<T>;
}  // namespace detail

// Preconditioning  D(x; σ) = c_skip·x + c_out·F(c_in·x, c_noise)
template <class T>
T c_skip(const T& sigma, double sigma_data) {
  static_assert(detail::real_valued<T>, "pass a double or a tensor, not an integer");
  return sigma_data * sigma_data / (sigma * sigma + sigma_data * sigma_data);
}
template <class T>
T c_out(const T& sigma, double sigma_data) {
  static_assert(detail::real_valued<T>, "pass a double or a tensor, not an integer");
  using std::sqrt;
  return sigma * sigma_data / sqrt(sigma * sigma + sigma_data * sigma_data);
}
template <class T>
T c_in(const T& sigma, double sigma_data) {
  static_assert(detail::real_valued<T>, "pass a double or a tensor, not an integer");
  using std::sqrt;
  return 1.0 / sqrt(sigma * sigma + sigma_data * sigma_data);
}

// What the network is told about σ: the raw σ (the reference, needed for its published weights) or
// EDM's ¼·ln σ.
enum class NoiseEmbedding { RawSigma, QuarterLogSigma };
template <class T>
T c_noise(const T& sigma, NoiseEmbedding mode) {
  static_assert(detail::real_valued<T>, "pass a double or a tensor, not an integer");
  using std::log;
  return mode == NoiseEmbedding::RawSigma ? sigma : 0.25 * log(sigma);
}

// Loss weightings w(σ) of the F-space loss w·‖F − T‖²; the x0-space weight is w / c_out².
enum class Weighting { SoftMinSnr, MinSnr, Snr, Uniform };
// With SNR = σ_d²/σ² the x0-space weights λ(σ) of ‖D − x0‖², in units of 1/σ_d², are: soft-min-SNR (the
// reference) SNR/(1 + SNR), a soft min(SNR, 1); min-SNR-γ min(SNR, γ); SNR itself; uniform EDM's own
// λ = 1/c_out². The F-space target is (x0 − c_skip·x)/c_out, so the F-space weight is λ·c_out²:
// soft-min-SNR (σ·σ_d)²/(σ² + σ_d²)², uniform 1.
template <class T>
T loss_weight(const T& sigma, double sigma_data, Weighting w, double gamma = 5.0) {
  static_assert(detail::real_valued<T>, "pass a double or a tensor, not an integer");
  using detail::ones_like;
  if (w == Weighting::Uniform) return ones_like(sigma);
  const double d2 = sigma_data * sigma_data;
  const T s2 = sigma * sigma;
  const T cout2 = s2 * d2 / (s2 + d2);
  const T snr = d2 / s2;
  switch (w) {
    case Weighting::SoftMinSnr: return cout2 * snr / (1.0 + snr) / d2;
    case Weighting::MinSnr: return cout2 * detail::min_with(snr, gamma) / d2;
    case Weighting::Snr: return cout2 * snr / d2;
    case Weighting::Uniform: break;
  }
  return ones_like(sigma);
}

// Classifier-free guidance on the denoised prediction, as the reference: D = D_u + s·(D_c − D_u) for
// s > 0, D_u for s ≤ 0 (so s = 1 is purely conditional).
template <class T>
T cfg(const T& conditional, const T& unconditional, double scale) {
  if (scale <= 0) return unconditional;
  return unconditional + (conditional - unconditional) * scale;
}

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
template <class T>
T sigma_cosine_interpolated(const T& u, double sigma_data, double sigma_min = 1e-3, double sigma_max = 1e3) {
  static_assert(detail::real_valued<T>, "pass a double or a tensor, not an integer");
  using std::tan;
  const double hi = std::atan(sigma_max / sigma_data), lo = std::atan(sigma_min / sigma_data);
  return sigma_data * tan((1.0 - u) * hi + u * lo);
}
// EDM log-normal: ln σ ~ N(p_mean, p_std²), given the standard-normal quantile z of u.
template <class T>
T sigma_log_normal(const T& z, double p_mean = -1.2, double p_std = 1.2) {
  static_assert(detail::real_valued<T>, "pass a double or a tensor, not an integer");
  using std::exp;
  return exp(p_mean + p_std * z);
}

}  // namespace haar::edm
