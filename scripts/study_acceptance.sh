#!/usr/bin/env bash
# The synthetic-study acceptance check of issue 14 (not part of ctest: 72 full sessions of 60-95 s
# simulated each; about 1 ms CPU per step on the issue-12 tissue model, so about 85 CPU-minutes to
# record, bench/RESULTS.md "study"): 3 cohorts x 8 participants x 3 attempts, scored, analysed, then
# checked by tests/study/acceptance_test.cpp (expert and novice separate on every headline metric,
# every novice learning curve improves over the attempts, a participant whose cohort is removed is
# reported as excluded). The check's output (per-metric p-values, per-curve medians and slopes) and
# the load at start and end go to OUT_DIR/acceptance.txt too.
#   JOBS=2 nice -n 19 scripts/study_acceptance.sh [OUT_DIR]
#                      (default build/study_acceptance; --resume keeps sessions recorded by an
#                       earlier, interrupted run)
set -euo pipefail
cd "$(dirname "$0")/.."
out=${1:-build/study_acceptance}
bin=build/staplesim
[ -x "$bin" ] || bash scripts/build.sh --target staplesim --target test_study
jobs=${JOBS:-$(nproc)}
mkdir -p "$out"
log="$out/acceptance.txt"
{ echo "start $(date -u '+%F %T') UTC, jobs $jobs, load: $(uptime)"; } | tee "$log"
time "$bin" synth-study --per-cohort 8 --attempts 3 --jobs "$jobs" --resume --out "$out/synth"
echo "recorded $(date -u "+%F %T") UTC (${SECONDS} s), load: $(uptime)" | tee -a "$log"
time "$bin" study "$out/synth/sessions" --jobs "$jobs" --scores-out "$out/scores" --out "$out/study"
STAPLESIM_ACCEPTANCE_DIR="$out" build/test_study --gtest_filter='StudyAcceptance.*' 2>&1 | tee -a "$log"
rc=${PIPESTATUS[0]}
echo "end $(date -u "+%F %T") UTC (${SECONDS} s), load: $(uptime)" | tee -a "$log"
exit "$rc"
