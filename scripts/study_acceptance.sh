#!/usr/bin/env bash
# The synthetic-study acceptance check of issue 14 (not part of ctest: 72 full sessions of 60-95 s
# simulated each took 17 CPU-minutes to record on the old tissue model, bench/RESULTS.md "study";
# JOBS=2 nice -n 10 on a shared 2-core machine: 33 min): 3 cohorts x 8 participants x 3 attempts,
# scored, analysed, then checked by tests/study/acceptance_test.cpp (expert and novice separate on
# the headline metrics, novices improve over attempts, a participant whose cohort is removed is
# reported as excluded).
#   scripts/study_acceptance.sh [OUT_DIR]      (default build/study_acceptance; --resume keeps
#                                               sessions recorded by an earlier, interrupted run)
set -euo pipefail
cd "$(dirname "$0")/.."
out=${1:-build/study_acceptance}
bin=build/staplesim
[ -x "$bin" ] || bash scripts/build.sh --target staplesim --target test_study
jobs=${JOBS:-$(nproc)}
time "$bin" synth-study --per-cohort 8 --attempts 3 --jobs "$jobs" --resume --out "$out/synth"
time "$bin" study "$out/synth/sessions" --jobs "$jobs" --scores-out "$out/scores" --out "$out/study"
STAPLESIM_ACCEPTANCE_DIR="$out" build/test_study --gtest_filter='StudyAcceptance.*'
