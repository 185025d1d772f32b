#include "haar/diffusion/edit.h"

#include <algorithm>
#include <chrono>

#include "haar/core/config.h"
#include "haar/core/error.h"
#include "haar/core/rng.h"
#include "haar/diffusion/diffusion_model.h"
#include "haar/core/edm.h"
#include "haar/models/module_state.h"
#include "haar/text/condition_walk.h"

namespace haar {
namespace {

// A trainable copy of the model's network, so stage 2 never touches the caller's weights.
HaarDiffusion copy_network(HaarDiffusionImpl& net, torch::Device device) {
  HaarDiffusion copy(net.config(), net.text ? net.text->options().vocab_size : 0);
  restore_state(*copy, named_state(net), "", "<in-memory model>");
  copy->to(device);
  return copy;
}

// One training-loss evaluation on the input at a fresh σ and noise (from the global generator, seeded
// per step by the caller).
torch::Tensor input_loss(HaarDiffusionImpl& net, const torch::Tensor& x0, const torch::Tensor& mask, const TextCondition& c) {
  const double u = torch::rand({1}, torch::kDouble).item<double>();
  const double sigma = edm::sigma_cosine_interpolated(u, net.config().denoiser.sigma_data);
  return net.loss(x0, torch::randn_like(x0), torch::full({1}, sigma, x0.options()), c, mask);
}

// Mean of the first and last 10 % of a loss curve (single steps are noisy: σ is random per step).
std::pair<double, double> ends(const std::vector<double>& v) {
  if (v.empty()) return {0, 0};
  const std::size_t w = std::max<std::size_t>(1, v.size() / 10);
  double a = 0, b = 0;
  for (std::size_t i = 0; i < w; ++i) a += v[i], b += v[v.size() - 1 - i];
  return {a / static_cast<double>(w), b / static_cast<double>(w)};
}

}  // namespace

WalkEvenness walk_evenness(const std::vector<double>& steps) {
  WalkEvenness w;
  for (double s : steps) w.path += s, w.largest_step = std::max(w.largest_step, s);
  w.largest_share = w.path > 0 ? w.largest_step / w.path : 0.0;
  return w;
}

void check_edit_options(const EditOptions& o) {
  if (!o.start_from_inversion) return;
  if (o.sampling.sampler.sampler == Sampler::EulerAncestral)
    throw ConfigError("edit: start 'inversion' needs a deterministic sampler (euler, heun or dpmpp_2m), not euler_a");
  if (o.sampling.steps < 2) throw ConfigError("edit: start 'inversion' needs at least 2 sampling steps");
}

void use_model_prior_guidance(EditOptions& o, const DiffusionModel& model) {
  o.sampling.prior_cfg_scale = model.prior_cfg_scale();
  o.sampling.prior_sigma_min = model.prior_sigma_min();
}

EditOptions read_edit_options(ConfigReader c) {
  EditOptions o;
  o.inversion_steps = c.get_in_range("inversion_steps", o.inversion_steps, 1, 1000000);
  o.inversion_lr = c.get_in_range("inversion_lr", o.inversion_lr, 0.0, 10.0);
  o.finetune_steps = c.get_in_range("finetune_steps", o.finetune_steps, 0, 1000000);
  o.finetune_lr = c.get_in_range("finetune_lr", o.finetune_lr, 0.0, 10.0);
  o.finetune = c.get("finetune", o.finetune);
  o.beta1 = c.get_in_range("beta1", o.beta1, 0.0, 1.0);
  o.beta2 = c.get_in_range("beta2", o.beta2, 0.0, 1.0);
  o.eps = c.get_in_range("eps", o.eps, 0.0, 1.0);
  o.weight_decay = c.get_in_range("weight_decay", o.weight_decay, 0.0, 10.0);
  o.finetune_ema = c.get_in_range("finetune_ema", o.finetune_ema, 0.0, 0.999999);
  o.alphas = c.get<std::vector<double>>("alphas", o.alphas);
  if (o.alphas.empty()) c.fail("alphas", "give at least one interpolation weight, e.g. [0, 0.5, 1]");
  ConfigReader s = c.section("sampling");
  o.sampling.steps = s.get_in_range("steps", o.sampling.steps, 1, 1000);
  o.sampling.cfg_scale = s.get_in_range("cfg_scale", o.sampling.cfg_scale, -100.0, 100.0);
  o.sampling.sampler.sampler = sampler_from_string(s.get_choice("sampler", "euler_a", {"euler_a", "euler", "heun", "dpmpp_2m"}));
  o.start_from_inversion = s.get_choice("start", "noise", {"noise", "inversion"}) == "inversion";
  s.finish();
  c.finish();
  return o;
}

EditResult edit_latents(DiffusionModel& model, const LatentMap& input, const std::string& prompt, const EditOptions& o,
                        const EditProgressFn& progress) {
  check_edit_options(o);  // before minutes of stages 1–2, not after
  const DiffusionModelConfig& mc = model.config();
  const int P = mc.guide_resolution, C = mc.unet.in_channels;
  if (input.latents.dim() != 3 || input.latents.size(0) != C || input.latents.size(1) != P || input.latents.size(2) != P)
    throw ShapeError("haar_edit: the input latent map is " + c10::str(input.latents.sizes()) + " but the model works on [" + std::to_string(C) +
                     ", " + std::to_string(P) + ", " + std::to_string(P) + "] (a map from another model?)");
  if (input.mask.sizes() != torch::IntArrayRef{P, P} || !input.mask.any().item<bool>())
    throw ShapeError("haar_edit: the input mask must be [" + std::to_string(P) + ", " + std::to_string(P) + "] with some texel set");
  const torch::Device device = model.device();
  const torch::Tensor mask = input.mask.to(device).view({1, 1, P, P});
  const torch::Tensor x0 = mc.normalizer.normalise(input.latents.to(device).unsqueeze(0), mask);
  const TextCondition target = model.encode({prompt});

  HaarDiffusion net = copy_network(*model.net(), device);
  EditResult result;

  using Clock = std::chrono::steady_clock;
  auto t0 = Clock::now();
  const auto lap = [&](int stage) {
    result.seconds[stage] = std::chrono::duration<double>(Clock::now() - t0).count();
    t0 = Clock::now();
  };

  // Stage 1: textual inversion against the frozen network.
  for (auto& p : net->parameters()) p.requires_grad_(false);
  net->eval();
  // A prior with its own encoder reads an embedding of its own, inverted alongside by the prior's loss.
  const auto with = [&](const torch::Tensor& context, const torch::Tensor& prior_context) {
    TextCondition c{context, target.mask};
    if (prior_context.defined()) c.prior_context = prior_context, c.prior_mask = target.prior_mask;
    return c;
  };
  torch::Tensor e_opt = target.context.detach().clone().requires_grad_(true);
  torch::Tensor p_opt = target.has_prior_encoding() ? target.prior_context.detach().clone().requires_grad_(true) : torch::Tensor();
  {
    std::vector<torch::Tensor> leaves{e_opt};
    if (p_opt.defined()) leaves.push_back(p_opt);
    torch::optim::Adam adam(leaves, torch::optim::AdamOptions(o.inversion_lr));
    std::vector<double> curve;
    for (int k = 0; k < o.inversion_steps; ++k) {
      torch::manual_seed(derive_seed(o.sampling.seed, "edit/inversion", static_cast<std::uint64_t>(k)));
      adam.zero_grad();
      const torch::Tensor loss = input_loss(*net, x0, mask, with(e_opt, p_opt));
      loss.backward();
      adam.step();
      curve.push_back(loss.item<double>());
      if (progress) progress(1, k + 1, o.inversion_steps);
    }
    std::tie(result.inversion_loss_start, result.inversion_loss_end) = ends(curve);
  }
  const TextCondition optimised = with(e_opt.detach(), p_opt.defined() ? p_opt.detach() : torch::Tensor());
  {
    const torch::Tensor tokens = target.mask.unsqueeze(-1).to(torch::kFloat);
    result.embedding_shift =
        ((optimised.context - target.context) * tokens).norm().item<double>() / std::max((target.context * tokens).norm().item<double>(), 1e-12);
  }
  lap(0);

  // Stage 2: fine-tune the copy with e_opt fixed.
  if (o.finetune && o.finetune_steps > 0) {
    // Only the U-Net: the condition is fixed from here on, and a frozen text encoder stays frozen.
    for (auto& p : net->unet->parameters()) p.requires_grad_(true);
    net->train();
    torch::optim::AdamW opt(net->unet->parameters(),
                            torch::optim::AdamWOptions(o.finetune_lr).betas({o.beta1, o.beta2}).eps(o.eps).weight_decay(o.weight_decay));
    HaarDiffusion ema = o.finetune_ema > 0 ? copy_network(*net, device) : nullptr;
    if (ema)
      for (auto& p : ema->parameters()) p.requires_grad_(false);
    std::vector<double> curve;
    for (int k = 0; k < o.finetune_steps; ++k) {
      torch::manual_seed(derive_seed(o.sampling.seed, "edit/finetune", static_cast<std::uint64_t>(k)));
      opt.zero_grad();
      const torch::Tensor loss = input_loss(*net, x0, mask, optimised);
      loss.backward();
      opt.step();
      if (ema) ema_update(*ema, *net, o.finetune_ema);
      curve.push_back(loss.item<double>());
      if (progress) progress(2, k + 1, o.finetune_steps);
    }
    std::tie(result.finetune_loss_start, result.finetune_loss_end) = ends(curve);
    if (ema) net = ema;
    net->eval();
  }
  lap(1);

  // Stage 3: one row per α, all from the same start (and the same ancestral noise stream).
  const auto states = static_cast<std::int64_t>(o.alphas.size());
  const TextCondition walk = walk_conditions(optimised, target, o.alphas);
  const torch::Tensor start =
      o.start_from_inversion ? invert_latents(*net, x0, optimised, o.sampling).expand({states, -1, -1, -1}).contiguous() : torch::Tensor();
  const torch::Tensor z = sample_latents(*net, walk, std::vector<std::uint64_t>(o.alphas.size(), 0), o.sampling, {}, start);
  for (std::int64_t i = 0; i < z.size(0); ++i) result.latents.push_back(z[i]);
  lap(2);
  return result;
}

}  // namespace haar
