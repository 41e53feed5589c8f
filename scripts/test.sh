#!/usr/bin/env bash
# Quick start, command 2: installs what is missing, builds everything and runs the whole test suite
# (GoogleTest via CTest). CI runs exactly this (.ci/run). Safe to run twice.
set -euo pipefail
cd "$(dirname "$0")/.."
start=$(date +%s)
bash scripts/build.sh
jobs=$(nproc 2>/dev/null || echo 2)
ctest --test-dir build --output-on-failure -j"$jobs" --timeout 900
echo "scripts/test.sh: finished in $(( $(date +%s) - start )) s"
