#!/usr/bin/env bash
# Trains the cpu strand VAE on the dataset of scripts/make_dataset.sh and encodes the dataset's latent
# hair maps with it. Resumes a killed run. ~27 min training + ~24 min encoding on 2 cores.
set -euo pipefail
cd "$(dirname "$0")/.."
DATA=${HAAR_DATA:-out/data/synth_train.h5}
RUN=${HAAR_RUN:-runs/vae_cpu}
RESUME=()
if [ -d "$RUN/checkpoints" ]; then RESUME=(--resume); fi
build/train_vae --config configs/vae/cpu.yaml --data "$DATA" --out "$RUN" "${RESUME[@]}"
build/haar_data encode "$DATA" --vae "$RUN/vae.safetensors" -r 64
