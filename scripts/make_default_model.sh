#!/usr/bin/env bash
# The whole recipe of the shipped default model (data/models/default/), end to end and seeded:
#   1. 2,000 procedural hairstyles, seed 1                     scripts/make_dataset.sh      ~13 min
#   2. the cpu strand VAE and the dataset's latent maps (T=64)  scripts/train_vae_cpu.sh     ~50 min
#   3. the cpu diffusion model, 10,000 steps                    scripts/train_diffusion_cpu.sh ~200 min
#   4. copy the model directory and evaluate it                 haar_eval → docs/eval/
# Each step resumes or skips what is already there. Times are for a 2-core CPU.
set -euo pipefail
cd "$(dirname "$0")/.."
scripts/build.sh >/dev/null
[ -f out/data/synth_train.h5 ] || scripts/make_dataset.sh
[ -f out/data/synth_train.latents.h5 ] || scripts/train_vae_cpu.sh
scripts/train_diffusion_cpu.sh --steps 10000
mkdir -p data/models/default
cp runs/diffusion_cpu/model/* data/models/default/
build/haar_eval --model data/models/default --data out/data/synth_train.h5 --prompts data/prompts/eval_simple.txt -o docs/eval
echo "default model: data/models/default  ·  report: docs/eval/report.md"
