#!/usr/bin/env bash
# Cross-build determinism test (the first 48.5 s of the expert session: grasp, both insertions, lock,
# fire, split and join — the whole state path; -O0 replay is the slow part) (DESIGN.md section 3, rule 8; issue "Session recording to SQLite and
# bit-for-bit replay"): the main build (g++ -O2) records the shipped expert session; a second build
# (clang++ -O1, only sim/, record/ and the verifier) replays it and must reproduce the state hash of
# every step and every event.   usage: run.sh MAIN_BUILD_DIR
set -euo pipefail
main_build=$(cd "$1" && pwd)
src=$(cd "$(dirname "$0")/../.." && pwd)
peer="$main_build/peer"
cxx=$(command -v clang++ || true)
opt="-O1"   # another compiler and optimisation level; -O0 Eigen makes the replay ~10x slower
if [ -z "$cxx" ]; then cxx=$(command -v g++); fi   # still a different -O level
cmake -S "$src" -B "$peer" -DSTAPLESIM_ONLY_SIM=ON -DCMAKE_BUILD_TYPE=Debug -DCMAKE_CXX_COMPILER="$cxx" \
      -DCMAKE_CXX_FLAGS_DEBUG="$opt" >/dev/null
cmake --build "$peer" --target staplesim-peer-verify -j"$(nproc)" >/dev/null
# The expert session as the main build recorded it, shared with the other tests (recorded once per
# build: tests/tools/expert_session.sh, ctest fixture sessions.expert); the peer verifies its first
# 48.5 s (the withdrawal after the join adds nothing to check).
db=$(bash "$src/tests/tools/expert_session.sh" "$main_build")
if ! "$peer/staplesim-peer-verify" --seconds 48.5 "$db"; then
  # Which build is wrong: the main build's own replay of the same steps (test_replay checks it on
  # every run as ReplayCli.RecordedSessionReplaysBitForBit; here only to label the failure).
  echo "run.sh: the peer did not reproduce the session; the main build's replay of it:" >&2
  "$main_build/staplesim" replay "$db" >&2 || true
  exit 1
fi
