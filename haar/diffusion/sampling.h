#pragma once
// Samplers of the probability-flow / reverse SDE on a σ schedule (k-diffusion's sampling.py; Karras et
// al. 2022): Euler-ancestral (the paper's), Euler, Heun (EDM's 2nd order) and DPM-Solver++(2M), plus
// classifier-free guidance with the conditional and unconditional passes in one batch.
#include <torch/torch.h>

#include <functional>
#include <string>
#include <vector>

namespace haar {

enum class Sampler { EulerAncestral, Euler, Heun, DpmPp2M };
Sampler sampler_from_string(const std::string& name);  // euler_a | euler | heun | dpmpp_2m; ConfigError otherwise
std::string to_string(Sampler s);

// D(x; σ): the denoised (x0) prediction for x [B, …] at one noise level σ.
using DenoiseFn = std::function<torch::Tensor(const torch::Tensor& x, double sigma)>;
// Fresh N(0, I) noise like x for step i (ancestral samplers); must be reproducible per sample.
using NoiseFn = std::function<torch::Tensor(int step)>;
// Called after each step with (step, steps).
using StepFn = std::function<void(int step, int steps)>;

struct SamplerOptions {
  Sampler sampler = Sampler::EulerAncestral;
  double eta = 1.0;  // ancestral noise scale (η = 1 in the reference)
};

// Denoiser evaluations of one sample over `steps` σ levels (Heun's last step is a plain Euler step).
int evaluations_per_sample(Sampler s, int steps);

// Integrates from x = σ_0·ε down the schedule `sigmas` (ending in 0, as karras_sigmas gives).
torch::Tensor sample(const DenoiseFn& denoise, torch::Tensor x, const std::vector<double>& sigmas, const NoiseFn& noise,
                     const SamplerOptions& options, const StepFn& on_step = {});

// The probability-flow ODE run backwards (DDIM-style inversion): from clean x0 up the same schedule
// (descending, ending in 0) with explicit Euler steps to the noise x(σ_0) from which the deterministic
// samplers return to about x0. The first step treats x0 as the state at σ_{N−1} (an error of ≈ σ_min);
// a one-step schedule has nothing to integrate and is refused.
torch::Tensor invert(const DenoiseFn& denoise, torch::Tensor x0, const std::vector<double>& sigmas, const StepFn& on_step = {});

// Classifier-free guidance (edm::cfg) with both passes in one batch: `both` evaluates [x; x] against
// [cond; uncond] and returns [D_c; D_u].
using PairDenoiseFn = std::function<torch::Tensor(const torch::Tensor& x2, double sigma)>;
DenoiseFn classifier_free_guidance(const PairDenoiseFn& both, double scale);

}  // namespace haar
