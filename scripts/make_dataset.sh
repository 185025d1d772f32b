#!/usr/bin/env bash
# The synthetic training set of the default model: 2,000 procedural hairstyles (seed 1), stored as
# recipes (~0.4 MB; strands are regrown on read), plus a contact sheet. ~13 min on 2 cores.
set -euo pipefail
cd "$(dirname "$0")/.."
OUT=${HAAR_DATA_OUT:-out/data}
mkdir -p "$OUT"
build/haar_data synth -n "${HAAR_COUNT:-2000}" --seed "${HAAR_SEED:-1}" -o "$OUT/synth_train.h5" --sheet "$OUT/synth_sheet.png"
build/haar_data stats "$OUT/synth_train.h5" --plot "$OUT/synth_lengths.png"
