#!/usr/bin/env bash
# Scale-out recipe for `staplesim study` with GNU parallel (Debian package `parallel`): every
# session is scored by its own process into a score file (with its questionnaire answers), then the
# score files are merged into the study. The result is byte for byte the study that
# `staplesim study SESSIONS --out DIR` computes on one machine (tests/study/study_cli_test.cpp).
#
#   scripts/study_parallel.sh SESSIONS_DIR OUT_DIR [extra `staplesim study` options for the merge]
#
# Environment: STAPLESIM (the executable; default `staplesim` on PATH), JOBS (parallel's -j;
# default: one per core), SCORE_ARGS (extra options for the scoring step, e.g. "--replay").
# Across machines: give parallel an --sshloginfile (the sessions and OUT_DIR/scores on a shared
# file system), or use the Slurm job array in scripts/study_slurm.sh.
set -euo pipefail
if [ $# -lt 2 ]; then
  echo "usage: $0 SESSIONS_DIR OUT_DIR [study options]" >&2
  exit 1
fi
sessions=$1
out=$2
shift 2
bin=${STAPLESIM:-staplesim}
command -v parallel >/dev/null || { echo "$0: GNU parallel is not installed (apt-get install parallel)" >&2; exit 5; }
mkdir -p "$out/scores"
# One process per session, one scoring thread each; --halt: stop at the first session that fails.
find "$sessions" -name '*.db' -type f | LC_ALL=C sort |
  parallel --will-cite --halt now,fail=1 ${JOBS:+-j "$JOBS"} \
    "$bin" study {} --scores-only --scores-out "$out/scores" --jobs 1 ${SCORE_ARGS:-} ">/dev/null"
"$bin" study --from-scores "$out/scores" --out "$out/study" "$@"
