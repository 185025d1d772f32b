#include "haar/diffusion/sampling.h"

#include <cmath>

#include "haar/core/error.h"
#include "haar/core/edm.h"

namespace haar {

Sampler sampler_from_string(const std::string& name) {
  if (name == "euler_a") return Sampler::EulerAncestral;
  if (name == "euler") return Sampler::Euler;
  if (name == "heun") return Sampler::Heun;
  if (name == "dpmpp_2m") return Sampler::DpmPp2M;
  throw ConfigError("unknown sampler '" + name + "'; choose euler_a, euler, heun or dpmpp_2m");
}

std::string to_string(Sampler s) {
  switch (s) {
    case Sampler::EulerAncestral: return "euler_a";
    case Sampler::Euler: return "euler";
    case Sampler::Heun: return "heun";
    case Sampler::DpmPp2M: return "dpmpp_2m";
  }
  return "?";
}

int evaluations_per_sample(Sampler s, int steps) { return s == Sampler::Heun ? 2 * steps - 1 : steps; }

namespace {

// dx/dσ of the probability-flow ODE, d = (x − D)/σ.
torch::Tensor derivative(const torch::Tensor& x, const torch::Tensor& denoised, double sigma) { return (x - denoised) / sigma; }

}  // namespace

torch::Tensor sample(const DenoiseFn& denoise, torch::Tensor x, const std::vector<double>& sigmas, const NoiseFn& noise,
                     const SamplerOptions& o, const StepFn& on_step) {
  if (sigmas.size() < 2 || sigmas.back() != 0.0) throw ShapeError("sample: the σ schedule must have ≥ 2 entries and end in 0");
  const int steps = static_cast<int>(sigmas.size()) - 1;
  torch::Tensor old_denoised;  // DPM++(2M) history
  for (int i = 0; i < steps; ++i) {
    const double s = sigmas[i], s_next = sigmas[i + 1];
    const torch::Tensor denoised = denoise(x, s);
    switch (o.sampler) {
      case Sampler::EulerAncestral: {
        const edm::AncestralStep a = edm::ancestral_step(s, s_next, o.eta);
        x = x + derivative(x, denoised, s) * (a.sigma_down - s);
        if (s_next > 0 && a.sigma_up > 0) x = x + noise(i) * a.sigma_up;
        break;
      }
      case Sampler::Euler: x = x + derivative(x, denoised, s) * (s_next - s); break;
      case Sampler::Heun: {
        const torch::Tensor d = derivative(x, denoised, s);
        const torch::Tensor x_euler = x + d * (s_next - s);
        if (s_next == 0) {
          x = x_euler;  // the last step has no σ to evaluate at: plain Euler, as EDM's Algorithm 1
        } else {
          const torch::Tensor d2 = derivative(x_euler, denoise(x_euler, s_next), s_next);
          x = x + (d + d2) * (0.5 * (s_next - s));
        }
        break;
      }
      case Sampler::DpmPp2M: {
        // In t = −ln σ: x ← (σ'/σ)·x − (e^{−h} − 1)·D̃, with D̃ the 2nd-order multistep combination.
        if (s_next == 0) {
          x = denoised;
        } else {
          const double t = -std::log(s), t_next = -std::log(s_next), h = t_next - t;
          torch::Tensor d = denoised;
          if (old_denoised.defined()) {
            const double h_last = t - (-std::log(sigmas[i - 1]));
            const double r = h_last / h;
            d = denoised * (1 + 1 / (2 * r)) - old_denoised * (1 / (2 * r));
          }
          x = x * (s_next / s) - d * std::expm1(-h);
        }
        old_denoised = denoised;
        break;
      }
    }
    if (on_step) on_step(i + 1, steps);
  }
  return x;
}

torch::Tensor invert(const DenoiseFn& denoise, torch::Tensor x, const std::vector<double>& sigmas, const StepFn& on_step) {
  if (sigmas.size() < 3 || sigmas.back() != 0.0) throw ShapeError("invert: the σ schedule must have ≥ 3 entries (2 steps) and end in 0");
  const int steps = static_cast<int>(sigmas.size()) - 2;
  for (int k = 0; k < steps; ++k) {
    const double s = sigmas[sigmas.size() - 2 - k], s_next = sigmas[sigmas.size() - 3 - k];
    x = x + derivative(x, denoise(x, s), s) * (s_next - s);
    if (on_step) on_step(k + 1, steps);
  }
  return x;
}

DenoiseFn classifier_free_guidance(const PairDenoiseFn& both, double scale) {
  return [both, scale](const torch::Tensor& x, double sigma) {
    const torch::Tensor d = both(torch::cat({x, x}), sigma);
    const auto parts = d.chunk(2);
    return edm::cfg(parts[0], parts[1], scale);
  };
}

}  // namespace haar
