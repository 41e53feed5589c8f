#!/usr/bin/env bash
# The shipped expert session (sessions/side_to_side.json driven by sessions/expert.trajectory.json),
# recorded ONCE per build of the executable and shared by every test that needs the whole session:
# the replay, export, render, scoring and parallel-verify tests (tests/cli/cli_helpers.hpp
# clitest::expert_session()), determinism.cross_build and determinism.cross_arch. ctest runs it
# first as the fixture `sessions.expert` (CMakeLists.txt); run alone, the first caller records and
# the others wait on the lock. One full expert simulation costs about a CPU-minute: recording it
# once instead of once per suite and per determinism test saves several of them per ctest run.
#   usage: expert_session.sh BUILD_DIR      prints the path of the session file
# Next to it: DB.out (what `staplesim record` printed) and DB.live.score.json (the live score, made
# with --score while the file had its temporary name DB.tmp; tests/scoring/expert_test.cpp).
# Keyed by the sha256 of the executable, the scene and the trajectory; sessions of another key are
# removed. Never modify the file: copy it.
set -euo pipefail
build=$(cd "$1" && pwd)
src=$(cd "$(dirname "$0")/../.." && pwd)
bin="$build/staplesim"
scene="$src/sessions/side_to_side.json"
traj="$src/sessions/expert.trajectory.json"
dir="$build/test_sessions"
mkdir -p "$dir"
key=$(cat "$bin" "$scene" "$traj" | sha256sum | cut -c1-16)
db="$dir/expert_$key.db"
exec 9>"$dir/expert.lock"
flock 9
if [ ! -s "$db" ] || [ ! -s "$db.out" ] || [ ! -s "$db.live.score.json" ]; then
  for f in "$dir"/expert_*; do
    [ -e "$f" ] || continue
    case "$f" in "$db"*) ;; *) rm -f "$f" ;; esac
  done
  rm -f "$db" "$db.tmp" "$db.tmp-wal" "$db.tmp-shm" "$db.out" "$db.live.score.json"
  if ! "$bin" record --scene "$scene" --input "$traj" --out "$db.tmp" --score "$db.live.score.json.tmp" \
      >"$db.out.tmp" 2>"$db.err"; then
    echo "expert_session.sh: recording the expert session failed:" >&2
    cat "$db.out.tmp" "$db.err" >&2
    exit 1
  fi
  mv "$db.live.score.json.tmp" "$db.live.score.json"
  mv "$db.out.tmp" "$db.out"
  mv "$db.tmp" "$db"
fi
echo "$db"
