#!/usr/bin/env bash
# One command from a fresh Debian 12 machine to a passing test suite: install, build, run ctest.
set -euo pipefail
cd "$(dirname "$0")/.."
scripts/install_deps.sh
scripts/build.sh
cd "${HAAR_BUILD_DIR:-build}"
ctest --output-on-failure -j "$(nproc)"
