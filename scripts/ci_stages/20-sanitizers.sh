#!/usr/bin/env bash
# CI stage: AddressSanitizer + UndefinedBehaviorSanitizer build (clang++, -O1) of the libraries that
# read untrusted input (sim, record) and of the test suites that matter for it (san_tests: the sim
# input/scene/mesh readers, the session reader/writer/codec/writer thread, the hardening unit tests
# and the fuzz corpus + crasher regressions; tests/fuzz/CMakeLists.txt), run with every report
# fatal. The same build directory (build-san/) holds the libFuzzer targets of 30-fuzz.sh.
# Safe to run twice (incremental; ccache). Measured on the 2-core machine: see README "Hardening".
set -euo pipefail
cd "$(dirname "$0")/../.."
bash scripts/deps.sh
export CCACHE_BASEDIR="$PWD"
start=$(date +%s)
SAN="-fsanitize=address,undefined -fno-sanitize-recover=undefined -fno-omit-frame-pointer"
# -gline-tables-only: file:line in every sanitizer report, without the full debug info that makes
# the compile and the link slower (30-fuzz.sh uses the same flags: one build directory).
cmake -S . -B build-san -DCMAKE_BUILD_TYPE=Sanitize -DCMAKE_CXX_COMPILER=clang++ -DSTAPLESIM_FUZZ=ON \
  -DSTAPLESIM_BUILD_TESTS=OFF "-DCMAKE_CXX_FLAGS=-O1 -gline-tables-only $SAN -fsanitize=fuzzer-no-link" >/dev/null
cmake --build build-san -j2 --target san_tests fuzz_scene fuzz_trajectory fuzz_ndjson fuzz_mesh fuzz_session
echo "20-sanitizers: build $(( $(date +%s) - start )) s" >&2
export ASAN_OPTIONS=detect_leaks=0:abort_on_error=0:strict_string_checks=1:detect_stack_use_after_return=1
export UBSAN_OPTIONS=print_stacktrace=1:halt_on_error=1
run_start=$(date +%s)
# The shipped expert file's input path runs here as Trajectory.ExpertTrajectoryStreamsToItsEnd (every
# frame read through the input source); the minute of expert physics is checked in ctest on the
# shared recording (ExpertSession.RunsThroughTheDefaultScene), not stepped again under ASan.
(cd build-san && ./tests/fuzz/san_tests --gtest_brief=1)
echo "20-sanitizers: san_tests $(( $(date +%s) - run_start )) s, stage $(( $(date +%s) - start )) s" >&2
