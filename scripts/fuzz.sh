#!/usr/bin/env bash
# Coverage-guided fuzzing of every reader (issue 39; docs/robustness.md): libFuzzer targets built with
# clang, AddressSanitizer and UndefinedBehaviorSanitizer (CMake option HAAR_FUZZ, sources in fuzz/).
#
#   scripts/fuzz.sh --build                  configure and build build-fuzz/ (HAAR_BUILD_DIR chooses it)
#   scripts/fuzz.sh --regress [--seconds N]  each target over its committed corpus fuzz/corpus/<target>/, then
#                                            N seconds of fuzzing from it (default 0): what CI runs
#   scripts/fuzz.sh --seconds N [TARGET...]  fuzz each target (default: all) N seconds from its corpus, two at
#                                            a time; prints executions and coverage as a markdown table
#   scripts/fuzz.sh --runs N [TARGET...]     the same, until N executions each
#
# New corpus inputs go to out/fuzz/<target>/corpus (the committed corpus is never modified); an input that
# makes a target fail is kept in out/fuzz/<target>/ as crash-*, leak-*, oom-* or timeout-*: reproduce it with
# build-fuzz/fuzz_<target> FILE, and add it to fuzz/corpus/<target>/ with its fix. Inputs that fail inside a
# third-party library haar cannot fix are kept in fuzz/findings/<target>/ instead (not run by --regress).
set -euo pipefail
cd "$(dirname "$0")/.."
BUILD=${HAAR_BUILD_DIR:-build-fuzz}
case "$BUILD" in /*) ;; *) BUILD=$PWD/$BUILD ;; esac
ALL=(data hair ply obj bin safetensors pth yaml hdf5 tokenizer)
MODE=fuzz
SECONDS_EACH=0
RUNS=0
TARGETS=()
while [ $# -gt 0 ]; do
  case "$1" in
    --build) MODE=build; shift ;;
    --regress) MODE=regress; shift ;;
    --seconds) SECONDS_EACH=$2; shift 2 ;;
    --runs) RUNS=$2; shift 2 ;;
    -h|--help) sed -n '2,15p' "$0" | sed 's/^# \{0,1\}//'; exit 0 ;;
    -*) echo "fuzz: unknown option '$1' (see --help)" >&2; exit 2 ;;
    *) TARGETS+=("$1"); shift ;;
  esac
done
[ ${#TARGETS[@]} -gt 0 ] || TARGETS=("${ALL[@]}")

if [ "$MODE" = build ]; then
  command -v clang++ >/dev/null || { echo "fuzz: clang++ not found; scripts/install_deps.sh installs clang" >&2; exit 2; }
  GEN=()
  if command -v ninja >/dev/null 2>&1 && [ ! -f "$BUILD/Makefile" ]; then GEN=(-G Ninja); fi
  CC=clang CXX=clang++ cmake -S . -B "$BUILD" "${GEN[@]}" -DCMAKE_BUILD_TYPE=RelWithDebInfo -DHAAR_FUZZ=ON
  cmake --build "$BUILD" -j "${HAAR_JOBS:-$(nproc)}"
  exit 0
fi

for t in "${TARGETS[@]}"; do
  [ -x "$BUILD/fuzz_$t" ] || { echo "fuzz: no $BUILD/fuzz_$t; run scripts/fuzz.sh --build first" >&2; exit 2; }
done
# Leaks are findings; LibTorch's and HDF5's one-time allocations at start-up are not (they happen before
# the first input, which libFuzzer's per-input leak check does not look at).
export ASAN_OPTIONS=${ASAN_OPTIONS:-detect_leaks=1:allocator_may_return_null=0}
export LSAN_OPTIONS=${LSAN_OPTIONS:-suppressions=$PWD/fuzz/lsan.supp:print_suppressions=0}
export UBSAN_OPTIONS=${UBSAN_OPTIONS:-print_stacktrace=1:halt_on_error=1}
OPTS=(-rss_limit_mb=4096 -timeout=20 -max_len=262144 -print_final_stats=1)
mkdir -p out/fuzz

# libhdf5 sizes some metadata-cache allocations from the file (1 TB for a corrupted one): in a tool the
# malloc fails and H5Fopen reports an error, which haar turns into "cannot open HDF5 file"; under ASan the
# failed malloc must return NULL the same way instead of aborting (libhdf5 is C: it checks malloc's result).
asan_for() { if [ "$1" = hdf5 ]; then echo "$ASAN_OPTIONS:allocator_may_return_null=1"; else echo "$ASAN_OPTIONS"; fi; }

run_one() {  # TARGET: fuzz it from a copy of its corpus; its log in out/fuzz/TARGET.log
  local t=$1 dir=out/fuzz/$1
  rm -rf "$dir" && mkdir -p "$dir/corpus"
  cp fuzz/corpus/"$t"/* "$dir/corpus/"
  local limit=()
  [ "$RUNS" -gt 0 ] && limit+=(-runs="$RUNS")
  [ "$SECONDS_EACH" -gt 0 ] && limit+=(-max_total_time="$SECONDS_EACH")
  (cd "$dir" && ASAN_OPTIONS=$(asan_for "$t") "$BUILD/fuzz_$t" "${OPTS[@]}" "${limit[@]}" corpus >"../$t.log" 2>&1)
}

summary() {  # TARGET: | target | executions | exec/s | coverage | features | corpus | result |
  local t=$1 log=out/fuzz/$1.log status=${2:-ok}
  local done_line runs rate cov ft corp
  done_line=$(grep -E '^#[0-9]+[[:space:]]+(DONE|INITED|NEW|REDUCE|pulse)' "$log" | tail -1 || true)
  runs=$(grep -oE 'stat::number_of_executed_units: [0-9]+' "$log" | awk '{print $2}' | tail -1 || true)
  rate=$(echo "$done_line" | grep -oE 'exec/s: [0-9]+' | awk '{print $2}' || true)
  cov=$(echo "$done_line" | grep -oE 'cov: [0-9]+' | awk '{print $2}' || true)
  ft=$(echo "$done_line" | grep -oE 'ft: [0-9]+' | awk '{print $2}' || true)
  corp=$(echo "$done_line" | grep -oE 'corp: [0-9]+' | awk '{print $2}' || true)
  echo "| $t | ${runs:-?} | ${rate:-?} | ${cov:-?} | ${ft:-?} | ${corp:-?} | $status |"
}

if [ "$MODE" = regress ]; then
  OPTS+=(-seed=1)  # the same mutations every run: CI is not a lottery
  fail=0
  echo "| target | executions | exec/s | coverage (edges) | features | corpus | result |"
  echo "|---|---|---|---|---|---|---|"
  for t in "${TARGETS[@]}"; do
    # The committed inputs once each (findings fixed stay fixed), then a short run from them.
    if ! ASAN_OPTIONS=$(asan_for "$t") "$BUILD/fuzz_$t" "${OPTS[@]}" -runs=0 fuzz/corpus/"$t"/* >"out/fuzz/$t.regress.log" 2>&1; then
      echo "| $t | | | | | | corpus input fails |"; tail -30 "out/fuzz/$t.regress.log" >&2; fail=1; continue
    fi
    if [ "$t" = hdf5 ]; then
      # libhdf5 1.10.8 has memory errors of its own that fuzzing reaches in minutes (docs/robustness.md);
      # CI runs its corpus only, so that it fails on haar's defects, not libhdf5's.
      echo "| $t | $(ls fuzz/corpus/"$t" | wc -l) inputs | | | | | ok (corpus only: libhdf5's own findings) |"
    elif [ "$SECONDS_EACH" -gt 0 ]; then
      if run_one "$t"; then summary "$t"; else summary "$t" "FINDING (out/fuzz/$t/)"; tail -30 "out/fuzz/$t.log" >&2; fail=1; fi
    else
      echo "| $t | $(ls fuzz/corpus/"$t" | wc -l) inputs | | | | | ok |"
    fi
  done
  exit $fail
fi

# Fuzzing proper: two targets at a time (one per core).
echo "| target | executions | exec/s | coverage (edges) | features | corpus | result |"
echo "|---|---|---|---|---|---|---|"
fail=0
i=0
while [ $i -lt ${#TARGETS[@]} ]; do
  pids=()
  batch=("${TARGETS[@]:$i:2}")
  for t in "${batch[@]}"; do run_one "$t" & pids+=($!); done
  for k in "${!batch[@]}"; do
    t=${batch[$k]}
    if wait "${pids[$k]}"; then summary "$t"; else summary "$t" "FINDING (out/fuzz/$t/)"; fail=1; fi
  done
  i=$((i + 2))
done
exit $fail
