#!/bin/bash
# Slurm job array that scores a study's sessions on a cluster, one array task per chunk of
# sessions, into score files on a shared file system; a dependent job merges them with
# `staplesim study --from-scores` (the same bytes as one machine's `staplesim study`, see
# scripts/study_parallel.sh and tests/study/study_cli_test.cpp, which runs its
# array tasks one by one as Slurm would, without a cluster).
#
# Submit (N = number of chunks; CHUNK sessions per task):
#   find /shared/study/sessions -name '*.db' | LC_ALL=C sort > /shared/study/sessions.txt
#   n=$(( ($(wc -l < /shared/study/sessions.txt) + CHUNK - 1) / CHUNK ))
#   jid=$(sbatch --parsable --array=0-$((n - 1))%50 \
#         --export=ALL,LIST=/shared/study/sessions.txt,OUT=/shared/study/scores,CHUNK=20 scripts/study_slurm.sh)
#   sbatch --dependency=afterok:$jid --wrap \
#         "staplesim study --from-scores /shared/study/scores --out /shared/study/result"
#
# LIST: file with one session path per line; OUT: folder for the score files; CHUNK: sessions per
# task (default 20); STAPLESIM: the executable (default staplesim on PATH); SCORE_ARGS: e.g. --replay.
#SBATCH --job-name=staplesim-score
#SBATCH --cpus-per-task=1
#SBATCH --mem=2G
#SBATCH --time=01:00:00
#SBATCH --output=staplesim-score-%A_%a.log
set -euo pipefail
: "${LIST:?set LIST to the file listing the sessions}"
: "${OUT:?set OUT to the score folder}"
chunk=${CHUNK:-20}
task=${SLURM_ARRAY_TASK_ID:?run as a Slurm array task}
bin=${STAPLESIM:-staplesim}
mkdir -p "$OUT"
first=$(( task * chunk + 1 ))
last=$(( first + chunk - 1 ))
mapfile -t mine < <(sed -n "${first},${last}p" "$LIST")
[ ${#mine[@]} -gt 0 ] || exit 0
# Score files are named after the session file; a re-run task overwrites its own files only.
"$bin" study "${mine[@]}" --scores-only --scores-out "$OUT" --jobs "${SLURM_CPUS_PER_TASK:-1}" ${SCORE_ARGS:-}
