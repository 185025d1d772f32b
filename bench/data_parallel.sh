#!/usr/bin/env bash
# Data-parallel training on this machine (issue 36; docs/training.md): steps/s of train_diffusion with
# configs/diffusion/cpu.yaml (global batch 16) as 1 process and as 2 ranks, one thread each, side by side
# in one run, the scaling efficiency (speed-up / ranks), and as a control two independent processes with
# a rank's share of the batch (8) at once: what two ranks could reach without any communication on this
# machine's shared cores and memory. Then the all-reduce of the paper U-Net's parameter count between 2
# ranks (bench_allreduce). Rates are taken between a short and a long run, so start-up cancels out.
#   bench/data_parallel.sh [BUILD_DIR] [SCRATCH_DIR] [STEPS]
set -euo pipefail
bin=${1:-build} scratch=${2:-/tmp/haar_data_parallel_bench} steps=${3:-24}
rm -rf "$scratch" && mkdir -p "$scratch"
data=$scratch/data.h5
"$bin/haar_data" --threads 1 --log-level warn synth -n 32 --seed 1 -o "$data" >/dev/null
"$bin/haar_data" --threads 1 --log-level warn encode "$data" --vae data/models/default/vae.safetensors >/dev/null
args=(--threads 1 --log-level warn --config configs/diffusion/cpu.yaml --data "$data" --set train.validate_every=0
      --set train.preview_every=0 --set train.checkpoint_every=100000 --set preview.steps=1)
ms() { local t0; t0=$(date +%s%N); "$@" >/dev/null 2>&1; echo $((($(date +%s%N) - t0) / 1000000)); }
rate() {  # rate RANKS → steps/s between a 4-step and a $steps-step run
  local n=$1 short long run=()
  [ "$n" -gt 1 ] && run=("$bin/haar_launch" --log-level warn -n "$n" --)
  short=$(ms "${run[@]}" "$bin/train_diffusion" "${args[@]}" --steps 4 --out "$scratch/r${n}_short")
  long=$(ms "${run[@]}" "$bin/train_diffusion" "${args[@]}" --steps "$steps" --out "$scratch/r${n}_long")
  awk -v s="$short" -v l="$long" -v k="$steps" 'BEGIN { printf "%.3f", (k - 4) / ((l - s) / 1000) }'
}
independent() {  # steps/s of each of two unconnected processes at batch 8, run at the same time
  local short long
  short=$(ms sh -c "'$bin/train_diffusion' ${args[*]} --set data.batch_size=8 --steps 4 --out '$scratch/i_short_a' & \
                    '$bin/train_diffusion' ${args[*]} --set data.batch_size=8 --steps 4 --out '$scratch/i_short_b'; wait")
  long=$(ms sh -c "'$bin/train_diffusion' ${args[*]} --set data.batch_size=8 --steps $steps --out '$scratch/i_long_a' & \
                   '$bin/train_diffusion' ${args[*]} --set data.batch_size=8 --steps $steps --out '$scratch/i_long_b'; wait")
  awk -v s="$short" -v l="$long" -v k="$steps" 'BEGIN { printf "%.3f", (k - 4) / ((l - s) / 1000) }'
}
r1=$(rate 1)
r2=$(rate 2)
ri=$(independent)
echo "| processes | threads each | steps/s | speed-up | scaling efficiency |"
echo "| --- | --- | --- | --- | --- |"
echo "| 1 | 1 | $r1 | 1.00 | 1.00 |"
awk -v a="$r1" -v b="$r2" 'BEGIN { printf "| 2 ranks | 1 | %s | %.2f | %.2f |\n", b, b / a, b / a / 2 }'
awk -v a="$r1" -v b="$ri" 'BEGIN { printf "| control: 2 unconnected processes, batch 8 each | 1 | %s each | %.2f | %.2f |\n", b, b / a, b / a / 2 }'
echo
echo "| backend | ranks | values | buckets | all-reduce | algorithm bandwidth | bus bandwidth |"
echo "| --- | --- | --- | --- | --- | --- | --- |"
"$bin/haar_launch" --log-level warn -n 2 -- "$bin/bench_allreduce" --threads 1 --log-level warn --runs 3
