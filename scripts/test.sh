#!/usr/bin/env bash
# Quick start, command 2: installs what is missing, builds everything and runs the whole test suite
# (GoogleTest via CTest). CI runs exactly this (.ci/run). Safe to run twice.
set -euo pipefail
cd "$(dirname "$0")/.."
start=$(date +%s)
bash scripts/deps.sh  # the build's packages first (the build needs them)
# The test-only packages (chromium for the report test, GNU parallel) and the aarch64 cross packages
# of determinism.cross_arch (scripts/cross_deps.sh; the test installs them itself if this failed)
# are downloaded and installed while the build compiles: on a fresh machine that is minutes of
# apt that would otherwise come before ctest or inside it. Its output: build/test_deps.log.
mkdir -p build
( bash scripts/test_deps.sh; bash scripts/cross_deps.sh || echo "cross_deps.sh failed: cross_arch retries" ) \
  >build/test_deps.log 2>&1 &
deps_pid=$!
build_start=$(date +%s)
bash scripts/build.sh
echo "scripts/test.sh: build finished in $(( $(date +%s) - build_start )) s" >&2
wait "$deps_pid" || true
tail -3 build/test_deps.log >&2 || true
jobs=$(nproc 2>/dev/null || echo 2)
# A clean clone has no ctest cost data, and ctest -j then starts the tests in registration order:
# the few long ones last, alone on the machine. The checked-in per-test times (a ctest run on the
# 2-core machine; refresh with: cp build/Testing/Temporary/CTestCostData.txt tests/ctest_cost_data.txt)
# make ctest start the longest first. A build tree's own cost data, once there, takes over.
if [ ! -e build/Testing/Temporary/CTestCostData.txt ] && [ -e tests/ctest_cost_data.txt ]; then
  mkdir -p build/Testing/Temporary
  cp tests/ctest_cost_data.txt build/Testing/Temporary/CTestCostData.txt
fi
ctest_start=$(date +%s)
# ctest runs $jobs tests at a time on the machine's cores, so each test's worlds step on one thread
# (the bits never depend on the thread count; tests/sim/parallel_step_test.cpp lifts this and
# compares one and two threads step by step, through the join).
STAPLESIM_THREADS=1 ctest --test-dir build --output-on-failure -j"$jobs" --timeout 900
echo "scripts/test.sh: ctest finished in $(( $(date +%s) - ctest_start )) s" >&2
# Further CI stages (sanitizer build, fuzzers, ...), one script each, run in name order; each
# installs what it needs and exits non-zero on failure.
for stage in scripts/ci_stages/*.sh; do
  [ -e "$stage" ] || continue
  echo "scripts/test.sh: stage $stage" >&2
  stage_start=$(date +%s)
  bash "$stage"
  echo "scripts/test.sh: stage $stage finished in $(( $(date +%s) - stage_start )) s" >&2
done
echo "scripts/test.sh: finished in $(( $(date +%s) - start )) s"
