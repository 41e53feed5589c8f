#!/usr/bin/env bash
# Configures and builds staplesim in build/ (Release: -O2, determinism flags). Safe to run twice.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/deps.sh
jobs=$(nproc 2>/dev/null || echo 2)
# ccache (if installed) keyed on paths relative to the checkout, so a fresh clone reuses the cache.
export CCACHE_BASEDIR="$PWD"
cmake -S . -B build -DCMAKE_BUILD_TYPE=Release >/dev/null
cmake --build build -j"$jobs" "$@"
