#!/usr/bin/env bash
# The main job on a fresh Debian 12 machine: install what is missing, build, then generate a hairstyle
# from a text prompt with the shipped default model (data/models/default). Prints where the files are.
#   scripts/demo.sh ["a prompt"]      (default: "long wavy hair with curtain bangs")
set -euo pipefail
cd "$(dirname "$0")/.."
scripts/install_deps.sh
# The build's own progress ([done/total] per file) stays visible: a first build takes ~15 minutes on 2 cores,
# a rebuild seconds.
echo "demo: building haar into ${HAAR_BUILD_DIR:-build}/ (first build: about 15 minutes on 2 cores)"
scripts/build.sh
OUT=${HAAR_OUT:-out/demo}
PROMPT=${1:-long wavy hair with curtain bangs}
"${HAAR_BUILD_DIR:-build}/haar_sample" --prompt "$PROMPT" --seed "${HAAR_SEED:-1}" --strands "${HAAR_STRANDS:-100000}" -o "$OUT" \
  --formats data,ply,usda,png --log-level warn
echo
echo "haar: \"$PROMPT\""
echo "  strands (USC .data)      $OUT/sample_000.data"
echo "  strands (PLY, Blender)   $OUT/sample_000.ply"
echo "  strands (USD curves)     $OUT/sample_000.usda"
echo "  guide strands            $OUT/sample_000_guides.ply"
echo "  latent map               $OUT/sample_000_latent.safetensors"
echo "  preview                  $OUT/sample_000.png"
