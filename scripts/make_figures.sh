#!/usr/bin/env bash
# Regenerates the figures and reports of the README and docs/ from the shipped default model (run after
# scripts/make_default_model.sh). Times are for a 2-core CPU.
#   docs/images/prompts.png           eight prompts that differ in length, texture and bangs     ~1 min
#   docs/images/edit_strip.png        haar_edit of a "long straight hair" sample → "short hair"   ~4 min
#   docs/eval/edit*.json              that edit's measurements: with and without fine-tuning, and from noise
#   docs/eval/                        haar_eval report                                             ~7 min
#   docs/benchmarks.json, out/bench/  bench_pipeline (a default haar_edit included) and bench_unet  ~9 min
# haar_eval -o docs/eval writes report.json, lengths.png, curvature.png and samples.png, and replaces only its own
# section of the curated docs/eval/report.md (between the haar_eval:begin/end comments).
# The other figures of docs/images/ are not made here: synth_sheet.png is scripts/make_dataset.sh's
# out/data/synth_sheet.png; prompts_texture.png, bangs_samples.png and vae_roundtrip.png were made by hand
# (docs/eval/report.md says how).
set -euo pipefail
cd "$(dirname "$0")/.."
M=${HAAR_MODEL:-data/models/default}
OUT=out/figures
PROMPTS=("short straight hair" "long straight hair" "long curly hair" "chin length wavy hair with bangs"
         "shoulder length kinky hair" "very long wavy hair" "short curly hair with curtain bangs" "medium straight hair with blunt bangs")
args=()
for p in "${PROMPTS[@]}"; do args+=(-p "$p"); done
build/haar_sample --model "$M" "${args[@]}" --seed 1 --strands 30000 --formats png -o "$OUT/prompts" --sheet docs/images/prompts.png
# Free-form prompts, none of them a training caption (docs/text_encoder.md).
FREE=("hair down to her waist in loose ringlets" "a cropped cut" "she has long straight hair past her shoulders"
      "shoulder-length hair with soft waves and curtain bangs" "a pixie cut with a side-swept fringe" "tight coily curls, short"
      "a sleek chin-length bob, no bangs" "long flowing waves parted in the middle" "messy medium-length curls with choppy bangs"
      "very long kinky hair" "a short wavy cut with a bare forehead" "mid-length straight hair with a blunt fringe")
args=()
for p in "${FREE[@]}"; do args+=(-p "$p"); done
build/haar_sample --model "$M" "${args[@]}" --seed 1 --strands 30000 --formats png -o "$OUT/freeform" --sheet docs/images/freeform_prompts.png

build/haar_sample --model "$M" -p "long straight hair" --seed 3 --strands 0 --formats data -o "$OUT/edit_input"
build/haar_edit --model "$M" --input "$OUT/edit_input/sample_000_latent.safetensors" --prompt "short hair" --strands 0 -o "$OUT/edit"
build/haar_edit --model "$M" --input "$OUT/edit_input/sample_000_latent.safetensors" --prompt "short hair" --strands 0 --no-finetune -o "$OUT/edit_noft"
build/haar_edit --model "$M" --input "$OUT/edit_input/sample_000_latent.safetensors" --prompt "short hair" --strands 0 --config configs/edit_reference.yaml -o "$OUT/edit_noise"
cp "$OUT/edit/strip.png" docs/images/edit_strip.png
cp "$OUT/edit/edit.json" docs/eval/edit.json
cp "$OUT/edit_noft/edit.json" docs/eval/edit_no_finetune.json
cp "$OUT/edit_noise/edit.json" docs/eval/edit_from_noise.json

build/haar_eval --model "$M" --data out/data/synth_train.h5 --prompts data/prompts/eval_simple.txt --prompts data/prompts/eval_freeform.txt -o docs/eval
build/bench_pipeline --model "$M" --json docs/benchmarks.json --md out/bench/pipeline.md
build/bench_unet | tee out/bench/unet.txt
