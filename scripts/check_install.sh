#!/usr/bin/env bash
# haar as an installed library (issue 38; docs/cpp_library.md): installs BUILD_DIR into a fresh prefix,
# builds examples/prompt_to_hair against the installed package only (not the build tree), runs it, and
# runs an installed tool, which must find the installed data. CI runs it after the test suite.
#   scripts/check_install.sh [BUILD_DIR] [SCRATCH_DIR]
set -euo pipefail
cd "$(dirname "$0")/.."
build=${1:-build}
scratch=$(realpath -m "${2:-$build/install_check}")
rm -rf "$scratch" && mkdir -p "$scratch"
prefix=$scratch/prefix
cmake --install "$build" --prefix "$prefix" >"$scratch/install.log"
for f in include/haar/haar.h lib/cmake/haar/haarConfig.cmake share/haar/data/models/default/model.yaml bin/haar_sample; do
  [ -e "$prefix/$f" ] || { echo "check_install: $prefix/$f was not installed" >&2; exit 1; }
done
# Only the public headers: no internal layer that pulls LibTorch into a consumer's compile.
if find "$prefix/include" -name '*.h' | xargs grep -l '#include <torch' | grep -q .; then
  echo "check_install: an installed header includes LibTorch" >&2
  exit 1
fi
generator=()
command -v ninja >/dev/null && generator=(-G Ninja)
cmake -S examples/prompt_to_hair -B "$scratch/example" "${generator[@]}" -DCMAKE_BUILD_TYPE=Release -DCMAKE_PREFIX_PATH="$prefix" >"$scratch/configure.log"
cmake --build "$scratch/example" >"$scratch/build.log"
# No $HAAR_DATA_DIR: the example reads the installed data (GeneratorOptions::data_dir, set by the package).
env -u HAAR_DATA_DIR "$scratch/example/prompt_to_hair" "short curly hair" "$scratch/out/hair" 2000
for ext in data usda png; do
  [ -s "$scratch/out/hair.$ext" ] || { echo "check_install: the example wrote no hair.$ext" >&2; exit 1; }
done
env -u HAAR_DATA_DIR "$prefix/bin/haar_sample" --threads 2 --log-level warn -p "long straight hair" --steps 4 --strands 500 --formats data -o "$scratch/tool"
[ -s "$scratch/tool/sample_000.data" ] || { echo "check_install: the installed haar_sample wrote nothing" >&2; exit 1; }
echo "check_install: installed to $prefix; the example and the installed haar_sample each wrote a hairstyle"
