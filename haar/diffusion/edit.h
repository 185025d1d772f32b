#pragma once
// Imagic-style text editing of a hairstyle (haar-python-reference §7.2; Kawar et al. 2023):
//   1. textual inversion: the target prompt's embedding e_tgt is optimised into e_opt so that the frozen
//      denoiser reconstructs the input's latents under the training loss;
//   2. (optional) fine-tuning: a copy of the denoiser is trained on the input with e_opt fixed; stage 3
//      then samples an EMA of the copy's weights (finetune_ema), as the reference samples its EMA model;
//   3. sampling along c_α = α·e_tgt + (1 − α)·e_opt with shared noise: α = 0 gives the input back,
//      α = 1 the edit. The shared start is either fresh seeded noise (Imagic, the reference) or the
//      input inverted along the probability-flow ODE under e_opt (DDIM inversion), from which a
//      deterministic sampler at α = 0 returns close to the input itself.
// The model passed in is never modified (stage 2 trains a copy); nothing is written to disk here.
#include <torch/torch.h>

#include <functional>
#include <string>
#include <vector>

#include "haar/diffusion/generate.h"
#include "haar/models/latent_map.h"

namespace haar {

class ConfigReader;
class DiffusionModel;

struct EditOptions {
  int inversion_steps = 1500;  // textual inversion (Adam, torch defaults β = (0.9, 0.999), ε = 1e-8)
  double inversion_lr = 1e-3;
  int finetune_steps = 600;  // fine-tuning (AdamW); 0 or finetune = false skips it
  double finetune_lr = 1e-4;
  bool finetune = true;
  double beta1 = 0.95, beta2 = 0.999, eps = 1e-6, weight_decay = 1e-3;
  // Stage 3 samples with an EMA of the fine-tuned weights, started at the model's, when > 0; 0 samples
  // with the fine-tuned weights. The reference continues its checkpoint's EMA warm-up (≈ 0.9997 after
  // ~200k steps), so its sampled weights move only ≈ 16 % of the way in 600 steps.
  double finetune_ema = 0;
  std::vector<double> alphas = {0.0, 0.25, 0.5, 0.75, 1.0};
  bool start_from_inversion = false;  // sampling.start: noise (false) | inversion (true)
  GenerateOptions sampling;  // seed, steps, cfg, sampler of stage 3; seed also drives stages 1–2
};

// Reads (and finishes) an `edit:` section (configs/edit.yaml).
EditOptions read_edit_options(ConfigReader section);
// The model's own prior-mean guidance (model.yaml sampling.prior_*), which stage 3 samples with, as
// haar_sample does: the walk's conditions carry the prior's inverted embedding too.
void use_model_prior_guidance(EditOptions& options, const DiffusionModel& model);
// ConfigError for combinations that cannot work (inversion with the ancestral sampler or one step);
// edit_latents checks too, and tools call it once their flags have overridden the config.
void check_edit_options(const EditOptions& options);

struct EditResult {
  std::vector<torch::Tensor> latents;  // per α: normalised guide latents [C, P, P]
  double inversion_loss_start = 0, inversion_loss_end = 0;  // mean training loss, first / last 10 % of stage 1
  double finetune_loss_start = 0, finetune_loss_end = 0;
  // ‖e_opt − e_tgt‖ / ‖e_tgt‖ over the prompt's tokens: near 0 means stage 1 left the target prompt
  // in place, so the α walk interpolates between two almost equal conditions.
  double embedding_shift = 0;
  double seconds[3] = {0, 0, 0};  // wall time of inversion, fine-tuning, sampling the α walk
};

// Called as (stage 1 or 2, step, steps).
using EditProgressFn = std::function<void(int stage, int step, int steps)>;

// How evenly a sequence of states spreads its change, from the sizes of its steps (e.g. latent RMS between
// consecutive states): their sum, the largest, and its share of the sum, which is 1 / steps for an even
// walk and 1 for a single jump (0 when nothing changes).
struct WalkEvenness {
  double path = 0, largest_step = 0, largest_share = 0;
};
WalkEvenness walk_evenness(const std::vector<double>& steps);

// `input` holds the hairstyle's guide latents (raw VAE latents [C, P, P] and mask [P, P]).
EditResult edit_latents(DiffusionModel& model, const LatentMap& input, const std::string& prompt, const EditOptions& options,
                        const EditProgressFn& progress = {});

}  // namespace haar
