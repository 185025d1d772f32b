#!/usr/bin/env bash
# Data-parallel training on 2 Gloo ranks over loopback (issue 36), for TOOL (train_vae | train_diffusion):
#  1. haar_launch -n 2 ends at the same weights as one process with the same global batch (tolerance below);
#  2. a run of 2 ranks stopped at half its steps, resumed by 1 process, ends there too;
#  3. a rank killed with SIGKILL makes the other exit non-zero at once, naming it; the checkpoint resumes;
#  4. a rank stopped with SIGSTOP makes the other exit non-zero within --dist-timeout, naming it;
#  5. haar_launch fails with a failing rank; torchrun --no-python runs the trainer where torchrun is installed.
# The ranks run one thread each. Usage: check_data_parallel.sh BUILD_DIR SCRATCH_DIR TOOL
#
# Tolerance: the ranks compute their halves of each batch and average the gradients, one process the whole
# batch: the same sums in another order, so the weights differ by float32 rounding, about one ulp per step
# (measured after 6 steps: ≤ 1.5e-8 per value, 1e-8 relative L2). Allowed: 1e-6 per value (~100 ulps of a
# weight of 0.1) and 1e-6 relative L2 (model and EMA together). A real fault is far beyond that: another
# shard or batch changes the step by ~lr = 3e-4 per value. AdamW does not see the scale of the gradient,
# so the mean's division is checked on the logged gradient norm and loss, which must agree to 1e-4
# (relative) with one process's at every step.
set -u
bin=$1 scratch=$2 tool=$3
rm -rf "$scratch" && mkdir -p "$scratch" || exit 1
fail() { echo "FAIL $tool: $*"; exit 1; }
common=(--threads 1 --log-level warn --seed 3)
data=$scratch/data.h5
"$bin/haar_data" --threads 1 --log-level warn synth -n 6 --seed 1 --val-fraction 0.34 -o "$data" >/dev/null || fail "haar_data synth"
case "$tool" in
  train_vae)
    config=configs/vae/cpu.yaml
    set_args=(--set data.per_hairstyle=32 --set data.batch_size=16 --set model.encoder_width=32 --set model.decoder_width=32
              --set model.decoder_layers=2 --set head.scalp_resolution=32 --set train.log_every=1 --set train.checkpoint_every=3
              --set train.validate_every=0 --set train.preview_every=0) ;;
  train_diffusion)
    config=configs/diffusion/cpu.yaml
    "$bin/haar_data" --threads 1 --log-level warn encode "$data" --vae data/models/default/vae.safetensors -r 16 >/dev/null ||
      fail "haar_data encode"
    set_args=(--set data.batch_size=4 --set model.unet.model_channels=32 --set model.unet.context_dim=32 --set model.text.width=32
              --set model.text.layers=1 --set model.latents.guide_resolution=8 --set head.scalp_resolution=16 --set preview.steps=2
              --set train.log_every=1 --set train.checkpoint_every=3 --set train.validate_every=0 --set train.preview_every=0) ;;
  *) fail "unknown tool (train_vae | train_diffusion)" ;;
esac
args=("${common[@]}" --config "$config" --data "$data" "${set_args[@]}")
launch() { "$bin/haar_launch" --log-level warn -n 2 -- "$bin/$tool" "$@"; }
compare() { "$bin/tests/compare_weights" "$1/checkpoints/$3/weights.safetensors" "$2/checkpoints/$3/weights.safetensors" --max-abs 1e-6 --max-rel 1e-6; }
# same_metric KEY A.jsonl B.jsonl: KEY's value agrees to 1e-4 (relative) on every line.
same_metric() {
  paste -d' ' <(grep -o "\"$1\":[^,}]*" "$2" | cut -d: -f2) <(grep -o "\"$1\":[^,}]*" "$3" | cut -d: -f2) |
    awk -v key="$1" '{ n++; d = $1 - $2; if (d < 0) d = -d; r = $2 < 0 ? -$2 : $2; if (d > 1e-4 * r + 1e-12) { print key " differs at line " n ": " $1 " vs " $2; bad = 1 } }
                     END { if (n == 0) { print "no " key " logged"; bad = 1 } exit bad }'
}

# 1. Two ranks against one process.
"$bin/$tool" "${args[@]}" --steps 6 --out "$scratch/one" >"$scratch/one.log" 2>&1 || { tail "$scratch/one.log"; fail "one process failed"; }
launch "${args[@]}" --steps 6 --out "$scratch/two" >"$scratch/two.log" 2>&1 || { tail "$scratch/two.log"; fail "2 ranks failed"; }
grep -q '"world_size": 2' "$scratch/two/checkpoints/step-000000006/trainer.json" || fail "the 2-rank checkpoint does not record world_size 2"
out=$(compare "$scratch/two" "$scratch/one" step-000000006) || fail "2 ranks differ from one process: $out"
echo "ok   2 ranks = 1 process after 6 steps: $out"
[ "$(wc -l <"$scratch/two/metrics.jsonl")" = "$(wc -l <"$scratch/one/metrics.jsonl")" ] || fail "the 2-rank metrics log has another length"
for key in loss grad_norm; do
  out=$(same_metric "$key" "$scratch/two/metrics.jsonl" "$scratch/one/metrics.jsonl") || fail "metrics.jsonl: $out"
done
echo "ok   the 2-rank loss and gradient norm equal one process's at every step"

# 2. Resume a 2-rank checkpoint in one process.
launch "${args[@]}" --steps 3 --out "$scratch/half" >"$scratch/half.log" 2>&1 || { tail "$scratch/half.log"; fail "2 ranks (3 steps) failed"; }
"$bin/$tool" "${args[@]}" --steps 6 --out "$scratch/half" --resume >>"$scratch/half.log" 2>&1 || { tail "$scratch/half.log"; fail "the 1-process resume failed"; }
out=$(compare "$scratch/half" "$scratch/one" step-000000006) || fail "2 ranks resumed by 1 process differ: $out"
echo "ok   2 ranks for 3 steps, 1 process for 3 more = 1 process for 6: $out"

# 3-4. Faults: the ranks started by hand (as srun or torchrun would), one killed or stopped after the first checkpoint.
port_of() { "$bin/haar_launch" --log-level warn -n 1 -- sh -c 'echo $MASTER_PORT'; }
fault() {  # fault SIGNAL TIMEOUT_S NAME → leaves rank 0's exit status in $status and its seconds in $took
  local sig=$1 timeout=$2 name=$3 port
  port=$(port_of)
  for r in 0 1; do
    RANK=$r WORLD_SIZE=2 LOCAL_RANK=$r LOCAL_WORLD_SIZE=2 MASTER_ADDR=127.0.0.1 MASTER_PORT=$port \
      "$bin/$tool" "${args[@]}" --steps 100000 --dist-timeout "$timeout" --out "$scratch/$name" >"$scratch/$name.$r.log" 2>&1 &
    eval "pid$r=$!"
  done
  local waited=0
  until ls "$scratch/$name/checkpoints" 2>/dev/null | grep -q '^step-[0-9]*$'; do
    sleep 0.2
    waited=$((waited + 1))
    [ $waited -lt 600 ] || { kill -KILL "$pid0" "$pid1"; fail "$name: no checkpoint within 120 s"; }
  done
  local t0
  t0=$(date +%s%N)
  kill -"$sig" "$pid1"
  wait "$pid0"
  status=$?
  took=$((($(date +%s%N) - t0) / 1000000))
  kill -KILL "$pid1" 2>/dev/null
  wait "$pid1" 2>/dev/null
}
fault KILL 60 killed
[ "$status" -ne 0 ] || fail "rank 0 exited 0 after rank 1 was killed"
[ "$took" -lt 30000 ] || fail "rank 0 took $took ms to stop after rank 1 was killed"
grep -q "error: rank 0: .*rank 1" "$scratch/killed.0.log" || { tail -3 "$scratch/killed.0.log"; fail "rank 0's error does not name rank 1"; }
echo "ok   rank 1 killed: rank 0 exited with $status after $took ms: $(grep -o 'error: .*' "$scratch/killed.0.log" | cut -c1-160)"
last=$(ls -d "$scratch/killed/checkpoints"/step-* | sort | tail -1)
step=$((10#$(basename "$last" | sed 's/step-//')))
"$bin/$tool" "${args[@]}" --steps $((step + 1)) --out "$scratch/killed" --resume >"$scratch/killed.resume.log" 2>&1 ||
  { tail -3 "$scratch/killed.resume.log"; fail "the checkpoint left by the killed run does not resume"; }
echo "ok   its step-$step checkpoint resumes in one process"

fault STOP 4 stopped
[ "$status" -ne 0 ] || fail "rank 0 exited 0 after rank 1 stopped"
[ "$took" -lt 20000 ] || fail "rank 0 took $took ms (timeout 4 s) to stop after rank 1 stopped"
grep -q "error: rank 0: .*rank 1 sent no heartbeat" "$scratch/stopped.0.log" || { tail -3 "$scratch/stopped.0.log"; fail "rank 0's error does not name the stopped rank 1"; }
echo "ok   rank 1 stopped: rank 0 exited with $status after $took ms (--dist-timeout 4): $(grep -o 'error: .*' "$scratch/stopped.0.log" | cut -c1-160)"

# 5. The launchers.
"$bin/haar_launch" --log-level warn -n 2 -- sh -c 'exit $((RANK * 3))' 2>"$scratch/launch.err"
code=$?
[ "$code" = 3 ] && grep -q "rank 1 (pid [0-9]*) exited with code 3" "$scratch/launch.err" || fail "haar_launch with a failing rank: exit $code, $(cat "$scratch/launch.err")"
echo "ok   haar_launch exits with a failing rank's code and names it"
if command -v torchrun >/dev/null 2>&1; then
  # Rank 0 hosting the store (as haar_launch does) works with every LibTorch line.
  TORCH_DISABLE_SHARE_RDZV_TCP_STORE=1 torchrun --standalone --nproc-per-node 2 --no-python "$bin/$tool" "${args[@]}" --steps 3 \
    --out "$scratch/torchrun" >"$scratch/torchrun.log" 2>&1 || { tail "$scratch/torchrun.log"; fail "torchrun --no-python failed"; }
  out=$(compare "$scratch/torchrun" "$scratch/half" step-000000003) || fail "torchrun's 2 ranks differ from haar_launch's: $out"
  echo "ok   torchrun --no-python: the same weights as haar_launch after 3 steps"
  # torchrun's own shared store: works on LibTorch 2.x; LibTorch 1.13 stops at once with a line naming the fix.
  if torchrun --standalone --nproc-per-node 2 --no-python "$bin/$tool" "${args[@]}" --steps 3 --dist-timeout 5 \
    --out "$scratch/torchrun_shared" >"$scratch/torchrun_shared.log" 2>&1; then
    echo "ok   torchrun with its shared store"
  else
    grep -q "TORCH_DISABLE_SHARE_RDZV_TCP_STORE=1" "$scratch/torchrun_shared.log" || { tail "$scratch/torchrun_shared.log"; fail "torchrun with its shared store failed"; }
    echo "ok   torchrun with its shared store: refused in one line naming TORCH_DISABLE_SHARE_RDZV_TCP_STORE=1 (an older LibTorch)"
  fi
else
  echo "skip torchrun: not installed"
fi
echo "ok   $tool data parallel"
