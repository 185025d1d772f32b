#!/usr/bin/env bash
# The main job on a fresh Debian 12 machine: install what is missing, build, then grow a sample
# hairstyle on the default head and render it. Prints where the files are.
set -euo pipefail
cd "$(dirname "$0")/.."
scripts/install_deps.sh
scripts/build.sh >/dev/null
OUT=${HAAR_OUT:-out/demo}
mkdir -p "$OUT"
build/haar_data sample -o "$OUT/hairstyle.data" --length shoulder --texture wavy --bangs side_swept --parting left --seed "${HAAR_SEED:-3}"
build/haar_data convert "$OUT/hairstyle.data" "$OUT/hairstyle.ply"
build/haar_data convert "$OUT/hairstyle.data" "$OUT/hairstyle.usda"
build/haar_render "$OUT/hairstyle.data" -o "$OUT/hairstyle.png" --views front,three_quarter,left,back --size 512
echo
echo "haar demo outputs:"
echo "  strands (USC .data)      $OUT/hairstyle.data"
echo "  strands (PLY, Blender)   $OUT/hairstyle.ply"
echo "  strands (USD curves)     $OUT/hairstyle.usda"
echo "  preview                  $OUT/hairstyle.png"
