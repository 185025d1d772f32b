#!/usr/bin/env bash
# The published-weights path end to end (issue 38): `haar_data import-checkpoint` turns the fixtures of
# the authors' layout (fixtures/checkpoints/make_published_layout.py) into a model directory, haar_sample
# samples it from a condition file, and a prompt on a model without a text side is one clear error.
# Usage: check_import_checkpoint.sh BUILD_DIR SCRATCH_DIR
set -u
bin=$1 scratch=$2
rm -rf "$scratch" && mkdir -p "$scratch" || exit 1
fail() { echo "FAIL: $*"; exit 1; }
fixtures=tests/fixtures/checkpoints
common=(--threads 2 --log-level warn)
"$bin/haar_data" "${common[@]}" import-checkpoint --unet $fixtures/published_unet.pth \
  --strand-prior $fixtures/published_strand_prior.pth -o "$scratch/model" || fail "import-checkpoint"
for f in model.yaml diffusion.safetensors vae.safetensors; do
  [ -s "$scratch/model/$f" ] || fail "import-checkpoint wrote no $f"
done
# An occupied output directory is refused and left as it was.
"$bin/haar_data" "${common[@]}" import-checkpoint --unet $fixtures/published_unet.pth \
  --strand-prior $fixtures/published_strand_prior.pth -o "$scratch/model" 2>"$scratch/stderr" && fail "overwrote $scratch/model"
grep -q "exists" "$scratch/stderr" || fail "occupied -o: $(cat "$scratch/stderr")"

# A condition of 3 tokens × 24 floats (the fixture's context width), all 0.5, as safetensors: an 8-byte
# little-endian header length, the JSON header, then the data.
header='{"embedding":{"dtype":"F32","shape":[3,24],"data_offsets":[0,288]}}'
{
  printf "\\x$(printf %02x ${#header})\\x00\\x00\\x00\\x00\\x00\\x00\\x00"
  printf %s "$header"
  for _ in $(seq 72); do printf '\x00\x00\x00\x3f'; done
} >"$scratch/cond.safetensors"
"$bin/haar_sample" "${common[@]}" --model "$scratch/model" --condition "$scratch/cond.safetensors" --steps 4 --strands 500 \
  --seed 3 --formats data,ply,png -o "$scratch/out" || fail "haar_sample --condition"
for ext in data ply png; do
  ls "$scratch/out/"*."$ext" >/dev/null 2>&1 || fail "haar_sample wrote no .$ext"
done

# A prompt needs a text side the imported model does not have: one line that names --condition, exit ≠ 0.
"$bin/haar_sample" "${common[@]}" --model "$scratch/model" -p "long wavy hair" -o "$scratch/prompt" 2>"$scratch/stderr" &&
  fail "a prompt sampled a model without a text side"
[ "$(wc -l <"$scratch/stderr")" -eq 1 ] && grep -q -- "--condition" "$scratch/stderr" || fail "prompt error: $(cat "$scratch/stderr")"
[ -e "$scratch/prompt" ] && fail "the failed prompt left $scratch/prompt"
echo "ok: imported, sampled from a condition file, prompt refused with: $(cat "$scratch/stderr")"
