#!/usr/bin/env bash
# Trains the cpu diffusion preset on the latent store of scripts/train_vae_cpu.sh. Resumes a killed run.
# ~100 min on 2 cores (5,000 steps at ~0.85 steps/s). Extra flags pass through, e.g. --steps 10000 to continue.
# HAAR_LATENTS trains on another latent store, e.g. the pca codec's (see scripts/train_vae_cpu.sh).
# HAAR_CONFIG trains another config the same way, e.g. the warm-start stages of scripts/make_default_model.sh.
set -euo pipefail
cd "$(dirname "$0")/.."
DATA=${HAAR_DATA:-out/data/synth_train.h5}
RUN=${HAAR_RUN:-runs/diffusion_cpu}
RESUME=()
if [ -d "$RUN/checkpoints" ]; then RESUME=(--resume); fi
LATENTS=()
if [ -n "${HAAR_LATENTS:-}" ]; then LATENTS=(--latents "$HAAR_LATENTS"); fi
OMP_WAIT_POLICY=passive build/train_diffusion --config "${HAAR_CONFIG:-configs/diffusion/cpu.yaml}" --data "$DATA" --out "$RUN" "${RESUME[@]}" "${LATENTS[@]}" "$@"
