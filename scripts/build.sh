#!/usr/bin/env bash
# Configures and builds haar (Release, Ninja when available).
#
#   scripts/build.sh [CMAKE_ARGS...]                   Debian's LibTorch 1.13 (CPU), into build/
#   scripts/build.sh --torch pip [CMAKE_ARGS...]       PyTorch's LibTorch 2.11, CPU only, into build-pip/
#   scripts/build.sh --torch pip --cuda [CMAKE_ARGS]   the same with CUDA 13.0, into build-pip-cuda/
#
# HAAR_BUILD_DIR chooses the build folder, HAAR_JOBS the parallel jobs, HAAR_BUILD_TYPE the build type.
# --torch pip uses what scripts/install_deps.sh --torch pip put in ${HAAR_DEPS_DIR:-.deps}; it downloads nothing.
set -euo pipefail
cd "$(dirname "$0")/.."
TORCH=debian
CUDA=OFF
ARGS=()
while [ $# -gt 0 ]; do
  case "$1" in
    --torch) TORCH=${2:-}; shift 2 ;;
    --torch=*) TORCH=${1#--torch=}; shift ;;
    --cuda) CUDA=ON; shift ;;
    -h|--help) sed -n '2,9p' "$0" | sed 's/^# \{0,1\}//'; exit 0 ;;
    *) ARGS+=("$1"); shift ;;
  esac
done
case "$TORCH" in
  debian)
    if [ "$CUDA" = ON ]; then
      echo "build: Debian's LibTorch has no CUDA; use --torch pip --cuda (after scripts/install_deps.sh --torch pip)" >&2
      exit 2
    fi
    DEFAULT_DIR=build
    TORCH_ARGS=() ;;
  pip)
    PREFIX=${HAAR_DEPS_DIR:-$PWD/.deps}/libtorch-2.11.0-cu130
    if [ ! -f "$PREFIX/.complete" ]; then
      echo "build: no LibTorch 2.11 in $PREFIX; run scripts/install_deps.sh --torch pip first" >&2
      exit 2
    fi
    CUDA_HOME=${CUDA_HOME:-/usr/local/cuda}
    DEFAULT_DIR=build-pip
    [ "$CUDA" = ON ] && DEFAULT_DIR=build-pip-cuda
    TORCH_ARGS=(-DCMAKE_PREFIX_PATH="$PREFIX/torch" -DCUDAToolkit_ROOT="$CUDA_HOME" -DHAAR_WITH_CUDA=$CUDA) ;;
  *) echo "build: --torch must be debian or pip, not '$TORCH'" >&2; exit 2 ;;
esac
BUILD_DIR=${HAAR_BUILD_DIR:-$DEFAULT_DIR}
JOBS=${HAAR_JOBS:-$(nproc)}
GEN=()
if command -v ninja >/dev/null 2>&1 && [ ! -f "$BUILD_DIR/Makefile" ]; then GEN=(-G Ninja); fi
# Where install_deps.sh put the text encoder, when not in .deps.
DEPS_ARGS=()
if [ -n "${HAAR_DEPS_DIR:-}" ]; then DEPS_ARGS=(-DHAAR_DEPS_DIR="$HAAR_DEPS_DIR"); fi
cmake -S . -B "$BUILD_DIR" "${GEN[@]}" -DCMAKE_BUILD_TYPE="${HAAR_BUILD_TYPE:-Release}" "${TORCH_ARGS[@]}" "${DEPS_ARGS[@]}" "${ARGS[@]}"
cmake --build "$BUILD_DIR" -j "$JOBS"
