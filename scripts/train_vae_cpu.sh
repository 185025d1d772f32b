#!/usr/bin/env bash
# Trains the cpu strand VAE on the dataset of scripts/make_dataset.sh and encodes the dataset's latent
# hair maps with it. Resumes a killed run. ~27 min training + ~24 min encoding on 2 cores.
# The linear codec instead (~1 min fit + ~10 min encoding), into its own store:
#   HAAR_VAE_CONFIG=configs/vae/pca.yaml HAAR_RUN=runs/vae_pca HAAR_LATENTS=out/data/synth_train.pca.latents.h5 scripts/train_vae_cpu.sh
set -euo pipefail
cd "$(dirname "$0")/.."
DATA=${HAAR_DATA:-out/data/synth_train.h5}
RUN=${HAAR_RUN:-runs/vae_cpu}
CONFIG=${HAAR_VAE_CONFIG:-configs/vae/cpu.yaml}
OUT=()
if [ -n "${HAAR_LATENTS:-}" ]; then OUT=(-o "$HAAR_LATENTS"); fi
RESUME=()
if [ -d "$RUN/checkpoints" ]; then RESUME=(--resume); fi
build/train_vae --config "$CONFIG" --data "$DATA" --out "$RUN" "${RESUME[@]}"
build/haar_data encode "$DATA" --vae "$RUN/vae.safetensors" -r 64 "${OUT[@]}"
