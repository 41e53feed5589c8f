#!/usr/bin/env bash
# Quick start, command 1: installs what is missing, builds, and runs the main job on the shipped
# defaults (`staplesim demo`). Output goes to out/demo/ (override with DEMO_OUT=DIR).
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/build.sh --target staplesim
./build/staplesim demo --out "${DEMO_OUT:-out/demo}"
