#!/usr/bin/env bash
# The whole recipe of the shipped default model (data/models/default/), end to end and seeded:
#   1. 2,000 procedural hairstyles, seed 1                     scripts/make_dataset.sh      ~13 min
#   2. the cpu strand VAE and the dataset's latent maps (T=64)  scripts/train_vae_cpu.sh     ~50 min
#   3. the cpu diffusion model, 10,000 steps                    scripts/train_diffusion_cpu.sh ~200 min
#   4. + a 512-wide per-texel MLP, 2,000 steps                  configs/diffusion/cpu_texel.yaml   ~62 min
#   5. + the pooled prompt into that MLP, 1,500 steps           configs/diffusion/cpu_texture.yaml ~54 min
#   6. + a rank-16 prior mean with its own text encoder, alone   configs/diffusion/cpu_prior_own.yaml ~14 min
#   7. copy the model directory, set its prior guidance, and evaluate it   haar_eval → docs/eval/
# Each step resumes or skips what is already there. Times are for a 2-core CPU.
set -euo pipefail
cd "$(dirname "$0")/.."
PRIOR_CFG=2 PRIOR_SIGMA_MIN=10
scripts/build.sh >/dev/null
[ -f out/data/synth_train.h5 ] || scripts/make_dataset.sh
[ -f out/data/synth_train.latents.h5 ] || scripts/train_vae_cpu.sh
scripts/train_diffusion_cpu.sh --steps 10000
# Stages 4 to 6 warm-start from the previous stage's model directory (their init_from).
HAAR_CONFIG=configs/diffusion/cpu_texel.yaml HAAR_RUN=runs/diffusion_texel scripts/train_diffusion_cpu.sh
HAAR_CONFIG=configs/diffusion/cpu_texture.yaml HAAR_RUN=runs/diffusion_texel_text scripts/train_diffusion_cpu.sh
HAAR_CONFIG=configs/diffusion/cpu_prior_own.yaml HAAR_RUN=runs/prior_own scripts/train_diffusion_cpu.sh
mkdir -p data/models/default
cp runs/prior_own/model/* data/models/default/
# The prior's guidance, measured in docs/eval/report.md ("A prior mean with its own text encoder").
printf '  prior_cfg_scale: %s\n  prior_sigma_min: %s\n' "$PRIOR_CFG" "$PRIOR_SIGMA_MIN" >> data/models/default/model.yaml
build/haar_eval --model data/models/default --data out/data/synth_train.h5 --prompts data/prompts/eval_simple.txt \
  --prompts data/prompts/eval_freeform.txt -o docs/eval
echo "default model: data/models/default  ·  report: docs/eval/report.md"
